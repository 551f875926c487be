//! The in-process world: one mission (defending, then guiding), stepped in the order
//! of SPEC.md §9 by calling the pure [`stages`].
//!
//! ```text
//! let start = scenario.sample_start(&mut rng, None, None);
//! let mut world = World::new(&scenario, start, seed, WorldOptions::default());
//! while world.outcome.is_none() { world.step(&mut strategy, &mut PerfectLinks); }
//! ```

pub mod crash;
pub mod defender;
pub mod phase;
pub mod record;
pub mod sensing_stage;
pub mod sequential;
pub mod shared_work;
pub mod split;
pub mod stages;

#[cfg(test)]
mod fault_tests;

use std::sync::Arc;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::attackers::{AttackerParams, Barrier};
use crate::connectivity::ProtectedGraph;
use crate::dynamics::Robot;
use crate::formation::{Formation, FormationRate};
use crate::geometry::Disk;
use crate::math::Vec2;
use crate::negotiation::{EstimateMessage, neighbour_table_into, neighbours_within};
use crate::plant::Headings;
use crate::scenario::{InitialState, Scenario};
use crate::sensing::SwarmEstimate;

pub use crash::DefenderCrashes;
pub use defender::{DefenderDecision, DefenderStage, EstimateHistory, received_by, received_from, rejoin_estimate};
pub use phase::{Phase, PhaseEvent, PhaseTracker};
pub use record::{MissionSummary, MissionTally, StepInputs, StepRecord};
pub use sensing_stage::SensingStage;
pub use shared_work::SharedWork;
pub use stages::{DefenderStrategy, GuidingShape, LinkDelivery, MissionContext, Observation, PerfectLinks, Reopening};

/// How a mission ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Outcome {
    /// Surrounded and the swarm centre inside the safe area (success).
    Delivered,
    /// An attacker reached the protected area (failure).
    Breach,
    /// T_def defending steps or T_max steps passed.
    Timeout,
    /// Surrounded (true state), when [`WorldOptions::end_on_surround`] is set (training).
    Surrounded,
}

impl Outcome {
    /// The name used in summaries: "delivered", "breach", "timeout", "surrounded".
    pub fn name(self) -> &'static str {
        match self {
            Outcome::Delivered => "delivered",
            Outcome::Breach => "breach",
            Outcome::Timeout => "timeout",
            Outcome::Surrounded => "surrounded",
        }
    }
}

/// Steps `start..end` of a mission (0-based step indices, `end` excluded).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct StepRange {
    /// The first step inside.
    pub start: u32,
    /// The first step after.
    pub end: u32,
}

impl StepRange {
    /// Whether step `k` lies inside.
    pub fn contains(&self, k: u32) -> bool {
        (self.start..self.end).contains(&k)
    }
}

/// Options of one mission that are not part of the scenario.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct WorldOptions {
    /// End on the first true "surrounded" (training episodes) instead of running the guiding phase.
    pub end_on_surround: bool,
    /// "Without negotiation" starts (SPEC.md §9): p_c equal, the other components of each θ_i
    /// perturbed uniformly by ± this fraction of each parameter's range. `None`: all equal.
    pub perturb_estimates: Option<f64>,
    /// A sensor dropout: on these steps the navigation system measures no attacker and
    /// predicts its estimates instead ([`SensingStage::predict`]); the constellation's
    /// `sensor_dropout` fault. It must start at step 1 or later.
    pub sensor_dropout: Option<StepRange>,
}

/// The start-estimate perturbation of "without negotiation" (SPEC.md §9): ±10 % of each
/// parameter's range.
pub const WITHOUT_NEGOTIATION_PERTURBATION: f64 = 0.1;

/// "Without negotiation" (SPEC.md §9, paper Fig. 7): c_θ = 0, so no defender hears another,
/// and the start estimates perturbed by ±[`WITHOUT_NEGOTIATION_PERTURBATION`] of each
/// parameter's range (p_c equal), so that the defenders start in disagreement.
pub fn without_negotiation(scenario: &mut Scenario, options: &mut WorldOptions) {
    scenario.model.negotiation.gain = 0.0;
    options.perturb_estimates = Some(WITHOUT_NEGOTIATION_PERTURBATION);
}

/// Stream numbers of the ChaCha generator: the start, the sensing noise, the estimate perturbation.
pub const START_STREAM: u64 = 0;
/// Stream of the navigation system's measurement noise (used by [`SensingStage`]).
pub const SENSING_STREAM: u64 = 1;
/// Stream of the "without negotiation" start-estimate perturbation.
pub const PERTURB_STREAM: u64 = 2;

/// The seeded generator of one stream of a mission.
pub fn mission_rng(seed: u64, stream: u64) -> ChaCha8Rng {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(stream);
    rng
}

/// The `k`-th seed derived from a mission's `seed`: `seed` itself for k = 0, distinct
/// ones for the others (a split mission's sub-group k senses with it; a training start
/// that must be drawn again is drawn from it).
pub fn derived_seed(seed: u64, k: u64) -> u64 {
    seed.wrapping_add(k.wrapping_mul(0x9E37_79B9_7F4A_7C15))
}

/// One mission in one process. All fields are public so that tools and tests can look in.
pub struct World {
    /// The fixed facts of the mission.
    pub context: MissionContext,
    /// The swarm's hidden parameters (defenders never see them).
    pub attacker_params: AttackerParams,
    /// True defender states.
    pub defenders: Vec<Robot>,
    /// True attacker states.
    pub attackers: Vec<Robot>,
    /// Every robot's heading when the plant is unicycles (empty otherwise).
    pub headings: Headings,
    /// Each defender's decision state (θ_i, guiding shape).
    pub defender_stages: Vec<DefenderStage>,
    /// The navigation system and the team phase.
    pub sensing: SensingStage,
    /// The controller's protected graph.
    pub graph: ProtectedGraph,
    /// Steps taken so far.
    pub step: u32,
    /// How the mission ended (None while it runs).
    pub outcome: Option<Outcome>,
    /// The running totals (safety metrics, first surround).
    pub totals: MissionTally,
    /// The options it was started with.
    pub options: WorldOptions,
    /// The latest step's record (None before the first step).
    pub last: Option<StepRecord>,
    /// θ_i(0) per defender (what a restarted defender falls back on).
    pub initial_estimates: Vec<Formation>,
    /// Defender processes that crash and restart (none unless set after [`World::new`]):
    /// the constellation's defender kills, replayed.
    pub crashes: DefenderCrashes,
    /// Per defender, the last navigation broadcast it received (None before the first
    /// and after a crash): what it predicts from when it misses one.
    pub received_observations: Vec<Option<Arc<Observation>>>,
    /// The estimates sent at the latest steps, as far back as the longest link delay
    /// reaches (made at the first step, when the links are known; filled on the steps a
    /// fault applies).
    pub sent_estimates: Option<EstimateHistory>,
    /// Each defender's latest decision: what the controller holds for one that does not
    /// decide (None before its first).
    pub last_decisions: Vec<Option<DefenderDecision>>,
    /// Who hears whom at the latest step without faults ([`neighbour_table_into`]): kept
    /// so that each step refills the rows instead of allocating them.
    neighbour_rows: Vec<Vec<usize>>,
}

/// One step's decisions: the slot targets and rates the controller and the record take.
#[derive(Clone, Debug, PartialEq)]
pub struct TeamDecisions {
    /// p_i*(k+1) per defender.
    pub slots: Vec<Vec2>,
    /// v_i* per defender.
    pub slot_velocities: Vec<Vec2>,
    /// a_i as executed, per defender.
    pub rates: Vec<FormationRate>,
}

impl World {
    /// A world at the start `start` of `scenario`; `seed` seeds the sensing noise.
    pub fn new(scenario: &Scenario, start: InitialState, seed: u64, options: WorldOptions) -> Self {
        let context = MissionContext::of(scenario, &start);
        let estimates = initial_estimates(&start, seed, &options, &context);
        let n = start.defenders.len();
        let headings =
            Headings::at_start(&context.plant, n, start.formation.heading, &start.attackers, context.protected.centre);
        Self {
            headings,
            sensing: SensingStage::new(&context, start.attackers.len(), seed),
            attacker_params: start.attacker_params,
            defenders: start.defenders,
            attackers: start.attackers,
            defender_stages: estimates.iter().enumerate().map(|(i, &t)| DefenderStage::new(i, t)).collect(),
            initial_estimates: estimates,
            crashes: DefenderCrashes::default(),
            received_observations: vec![None; n],
            sent_estimates: None,
            last_decisions: vec![None; n],
            neighbour_rows: Vec::new(),
            graph: ProtectedGraph::default(),
            step: 0,
            outcome: None,
            totals: MissionTally::default(),
            options,
            last: None,
            context,
        }
    }

    /// θ_i per defender.
    pub fn estimates(&self) -> Vec<Formation> {
        self.defender_stages.iter().map(|d| d.theta).collect()
    }

    /// The team's phase tracker.
    pub fn tracker(&self) -> &PhaseTracker {
        &self.sensing.tracker
    }

    /// Re-opens the team's guiding loop toward a swarm that appeared later and holds the
    /// guiding phase while it is open ([`Reopening`], pattern-seq), or closes it again
    /// (`None`). Only a guiding team re-opens: each defender that froze a guiding shape.
    pub fn reopen(&mut self, reopening: Option<Reopening>) {
        self.sensing.tracker.held = reopening.is_some() && self.sensing.tracker.phase == Phase::Guiding;
        for stage in &mut self.defender_stages {
            stage.reopen(reopening);
        }
    }

    /// One step in the order of SPEC.md §9 ([`observe`](Self::observe), then
    /// [`decide`](Self::decide), then [`advance`](Self::advance)); sets
    /// [`World::outcome`] when the mission ends.
    pub fn step(&mut self, strategy: &mut dyn DefenderStrategy, links: &mut dyn LinkDelivery) -> &StepRecord {
        let observation = self.observe();
        let decided = self.decide(&observation, strategy, links);
        self.advance(&observation, decided)
    }

    /// Step k, first part: the navigation system's Observation(k) (measured, or predicted
    /// during a sensor dropout) and the team phase.
    pub fn observe(&mut self) -> Arc<Observation> {
        debug_assert!(self.outcome.is_none(), "stepping a finished mission");
        let ctx = &self.context;
        let dropout = self.options.sensor_dropout.is_some_and(|w| w.contains(self.step));
        let predicted = if dropout { self.sensing.predict(self.step, &self.defenders, ctx) } else { None };
        let (observation, _event) = match predicted {
            Some(observed) => observed,
            None => self.sensing.observe(self.step, &self.defenders, &self.attackers, ctx),
        };
        Arc::new(observation)
    }

    /// Step k, second part, the decision: every defender's rate (the strategy), its
    /// estimate sent and negotiated with what arrived, the transfer to this team and the
    /// slot targets. What Table V times as the decision part of a step.
    pub fn decide(
        &mut self,
        observation: &Arc<Observation>,
        strategy: &mut dyn DefenderStrategy,
        links: &mut dyn LinkDelivery,
    ) -> TeamDecisions {
        let step = self.step;
        let n = self.defender_stages.len();
        // Who heard the broadcast; the others predict it. One with nothing to predict from
        // (none received yet) takes it as heard.
        let heard: Vec<bool> =
            (0..n).map(|i| self.received_observations[i].is_none() || links.broadcast_delivered(step, i)).collect();
        for (received, _) in self.received_observations.iter_mut().zip(&heard).filter(|(_, h)| **h) {
            *received = Some(Arc::clone(observation));
        }
        let history = self.sent_estimates.get_or_insert_with(|| {
            let pairs = (0..n).flat_map(|i| (0..n).map(move |j| (i, j)));
            EstimateHistory::new(pairs.map(|(i, j)| links.delay_steps(i, j)).max().unwrap_or(0))
        });
        if self.crashes.is_empty() && history.horizon() == 0 && heard.iter().all(|&h| h) {
            self.decide_as_one_team(observation, strategy, links)
        } else {
            self.decide_with_faults(observation, &heard, strategy, links)
        }
    }

    /// Step k, last part: the controller's commands for the slot targets, the plant, the
    /// outcome on the true state and the step's record.
    pub fn advance(&mut self, observation: &Observation, decided: TeamDecisions) -> &StepRecord {
        let TeamDecisions { slots, slot_velocities, rates } = decided;
        let terms = stages::control_commands(&self.defenders, &slots, &slot_velocities, &mut self.graph, &self.context);
        let commands: Vec<Vec2> = terms.iter().map(|t| t.total()).collect();
        self.finish_step(observation, &commands, &slots, &rates, false)
    }

    /// Step k's last part for a strategy that commands every defender's acceleration
    /// itself from the true state, and decides its own phase: the comparison's baselines
    /// (crate `herding-baselines`). `commands` are its accelerations (the plant saturates
    /// them), `slots` the targets it tracks (for the record's tracking error, the defenders'
    /// own positions when it has none) and `tracker` its phase, which replaces the
    /// navigation system's in the record and the summary. The outcome (notes/baselines.md
    /// §1): a breach; delivered when guiding with D_S = 0 (the true swarm centre inside
    /// the safe area; the baselines' groups need not form the team's one closed loop);
    /// the time limits on the tracker's defending steps.
    pub fn advance_commanded(
        &mut self,
        observation: &Observation,
        commands: &[Vec2],
        slots: &[Vec2],
        tracker: PhaseTracker,
    ) -> &StepRecord {
        debug_assert_eq!(commands.len(), self.defenders.len());
        self.sensing.tracker = tracker;
        let rates = vec![FormationRate::default(); self.defenders.len()];
        self.finish_step(observation, commands, slots, &rates, true)
    }

    /// The plant, the outcome check, the record and the totals of one step with the
    /// defenders' `commands`; `commanded`: a strategy that commands the defenders itself
    /// ([`advance_commanded`](Self::advance_commanded)) set the phase tracker, and its
    /// outcome rule applies.
    fn finish_step(
        &mut self,
        observation: &Observation,
        commands: &[Vec2],
        slots: &[Vec2],
        rates: &[FormationRate],
        commanded: bool,
    ) -> &StepRecord {
        stages::move_defenders(&mut self.defenders, &mut self.headings, commands, &self.context);
        self.react_and_measure(observation, slots, rates, commanded, &[])
    }

    /// Step k's last part as one sub-group of a team split over several swarms
    /// ([`split`]), first half: the controller's commands for the slot targets, and the
    /// defenders moved. The attackers react in [`advance_attackers`](Self::advance_attackers)
    /// once every sub-group's defenders have moved.
    pub fn advance_defenders(&mut self, decided: TeamDecisions) -> TeamDecisions {
        let terms = stages::control_commands(
            &self.defenders,
            &decided.slots,
            &decided.slot_velocities,
            &mut self.graph,
            &self.context,
        );
        let commands: Vec<Vec2> = terms.iter().map(|t| t.total()).collect();
        stages::move_defenders(&mut self.defenders, &mut self.headings, &commands, &self.context);
        decided
    }

    /// Second half: this sub-group's attackers react to its moved defenders and to
    /// `others`, the other sub-groups'; then the outcome, the record and the totals.
    pub fn advance_attackers(
        &mut self,
        observation: &Observation,
        moved: &TeamDecisions,
        others: &[Barrier<'_>],
    ) -> &StepRecord {
        self.react_and_measure(observation, &moved.slots, &moved.rates, false, others)
    }

    /// The plant's second half (the attackers react, seeing `others` too), the outcome
    /// check, the record and the totals of one step.
    fn react_and_measure(
        &mut self,
        observation: &Observation,
        slots: &[Vec2],
        rates: &[FormationRate],
        commanded: bool,
        others: &[Barrier<'_>],
    ) -> &StepRecord {
        let ctx = &self.context;
        let report = stages::move_attackers(
            &self.defenders,
            &mut self.attackers,
            &mut self.headings,
            &self.attacker_params,
            ctx,
            others,
        );
        let truth = stages::check_outcome(&self.defenders, &self.attackers, ctx);
        self.step += 1;
        let estimates = self.estimates();
        let mut record = StepRecord::measure(
            &StepInputs {
                step: self.step,
                observation,
                defenders: &self.defenders,
                attackers: &self.attackers,
                estimates: &estimates,
                rates,
                slots,
                report: &report,
                truth: &truth,
            },
            &self.context,
        );
        self.totals.add(&record, &report, self.context.model.comm_radius);
        let tracker = self.sensing.tracker;
        self.outcome = if commanded {
            record.phase = tracker.phase;
            stages::decide_commanded_outcome(&truth, &tracker, self.step, record.distance_to_safe, &self.context)
        } else {
            stages::decide_outcome(
                &truth,
                tracker.phase,
                tracker.defending_steps,
                self.step,
                record.true_swarm_centre,
                self.options.end_on_surround,
                &self.context,
            )
        };
        self.last = Some(record);
        self.last.as_ref().expect("just set")
    }

    /// The decisions of a step without faults: the strategy decides for the whole team at
    /// once (one batch for a learned policy); every defender then sends θ_i(k), and
    /// negotiates with what arrived.
    fn decide_as_one_team(
        &mut self,
        observation: &Observation,
        strategy: &mut dyn DefenderStrategy,
        links: &mut dyn LinkDelivery,
    ) -> TeamDecisions {
        let ctx = &self.context;
        let proposed = match observation.phase {
            Phase::Defending => strategy.decide_team(observation, &self.estimates()),
            Phase::Guiding => vec![FormationRate::default(); self.defender_stages.len()],
        };
        // Every defender is here (no crashes), defender i at index i.
        let positions: Vec<Vec2> = observation.defenders.iter().map(|d| d.position).collect();
        neighbour_table_into(&positions, ctx.model.comm_radius, &mut self.neighbour_rows);
        let neighbours = &self.neighbour_rows;
        let mut shared = SharedWork::default();
        debug_assert!(self.defender_stages.iter().enumerate().all(|(k, d)| d.index == k));
        let messages: Vec<EstimateMessage> = self
            .defender_stages
            .iter_mut()
            .zip(proposed)
            .map(|(d, rate)| d.decide_in_team(observation, rate, neighbours[d.index].len(), ctx, &mut shared))
            .collect();
        let step = self.step;
        let mut received = Vec::with_capacity(messages.len());
        let decisions: Vec<DefenderDecision> = self
            .defender_stages
            .iter_mut()
            .map(|d| {
                let i = d.index;
                received_from(&neighbours[i], &messages, |j| links.delivered(step, j, i), &mut received);
                d.negotiate_in_team(&received, ctx, &mut shared)
            })
            .collect();
        TeamDecisions {
            slots: decisions.iter().map(|d| d.slot).collect(),
            slot_velocities: decisions.iter().map(|d| d.slot_velocity).collect(),
            rates: decisions.iter().map(|d| d.rate).collect(),
        }
    }

    /// The decisions of a step with faults, each defender on its own as in its process
    /// of the constellation: on the broadcast it heard or its prediction, a crashed
    /// defender sending nothing and its last decision held, a restarted one rejoining
    /// ([`crash`]), and each estimate arriving as late as its link's delay.
    fn decide_with_faults(
        &mut self,
        observation: &Arc<Observation>,
        heard: &[bool],
        strategy: &mut dyn DefenderStrategy,
        links: &mut dyn LinkDelivery,
    ) -> TeamDecisions {
        let ctx = &self.context;
        let r_com = ctx.model.comm_radius;
        let k = self.step;
        let n = self.defender_stages.len();
        let views: Vec<Arc<Observation>> = (0..n)
            .map(|i| match (&self.received_observations[i], heard[i]) {
                (Some(last), false) => Arc::new(last.predicted(k, ctx.model.dt)),
                _ => Arc::clone(observation),
            })
            .collect();
        let dies: Vec<bool> = (0..n).map(|i| self.crashes.dies_at(i, k)).collect();
        let rejoins: Vec<bool> = (0..n).map(|i| self.crashes.rejoins_at(i, k)).collect();
        let mut sent: Vec<Option<EstimateMessage>> = vec![None; n];
        for i in (0..n).filter(|&i| !rejoins[i]) {
            let message = self.defender_stages[i].decide(&views[i], strategy, ctx);
            sent[i] = (!dies[i]).then_some(message);
        }
        // A restarted defender starts from its neighbours' estimates of this step (each
        // restarted one waits for its own before it sends, so they do not hear each other).
        let rejoined: Vec<(usize, Formation)> = (0..n)
            .filter(|&i| rejoins[i])
            .map(|i| {
                let heard_from: Vec<EstimateMessage> =
                    neighbours_within(i, views[i].defenders.iter().map(|d| d.position), r_com)
                        .filter_map(|j| sent[j])
                        .collect();
                (i, rejoin_estimate(&heard_from, self.initial_estimates[i]))
            })
            .collect();
        for (i, theta) in rejoined {
            self.defender_stages[i] = DefenderStage::new(i, theta);
            sent[i] = Some(self.defender_stages[i].decide(&views[i], strategy, ctx));
        }
        let mut team = TeamDecisions {
            slots: Vec::with_capacity(n),
            slot_velocities: Vec::with_capacity(n),
            rates: Vec::with_capacity(n),
        };
        let history = self.sent_estimates.get_or_insert_with(EstimateHistory::default);
        history.record(k, sent.iter().flatten().copied().collect());
        for i in 0..n {
            let decision = if dies[i] {
                self.last_decisions[i]
            } else {
                let delay = |j: usize| links.delay_steps(j, i);
                let candidates = history.due(i, k, n, self.crashes.joined_at(i), delay);
                let received = received_by(i, &candidates, &views[i], r_com, |from| {
                    links.delivered(k - links.delay_steps(from, i), from, i)
                });
                let decision = self.defender_stages[i].negotiate(&received, ctx);
                self.last_decisions[i] = Some(decision);
                Some(decision)
            };
            match decision {
                Some(d) => {
                    team.slots.push(d.slot);
                    team.slot_velocities.push(d.slot_velocity);
                    team.rates.push(d.rate);
                }
                None => {
                    team.slots.push(self.defenders[i].position);
                    team.slot_velocities.push(Vec2::zeros());
                    team.rates.push(FormationRate::default());
                }
            }
        }
        for i in (0..n).filter(|&i| dies[i]) {
            self.crashes.restart(i, k);
            self.received_observations[i] = None;
        }
        team
    }

    /// Runs until the mission ends; returns the outcome.
    pub fn run(&mut self, strategy: &mut dyn DefenderStrategy, links: &mut dyn LinkDelivery) -> Outcome {
        strategy.reset(&self.context);
        while self.outcome.is_none() {
            self.step(strategy, links);
        }
        self.outcome.expect("loop ends with an outcome")
    }

    /// The summary of the mission so far ("running" while unfinished).
    pub fn summary(&self) -> MissionSummary {
        let tracker = self.tracker();
        MissionSummary::new(
            self.outcome.map_or("running", Outcome::name),
            &self.totals,
            tracker.defending_steps,
            tracker.reopen_count,
            self.defenders.len(),
            self.attackers.len(),
            self.attacker_params,
        )
    }

    /// True attacker positions.
    pub fn attacker_positions(&self) -> Vec<Vec2> {
        self.attackers.iter().map(|a| a.position).collect()
    }

    /// True defender positions.
    pub fn defender_positions(&self) -> Vec<Vec2> {
        self.defenders.iter().map(|d| d.position).collect()
    }

    /// The swarm descriptors of the true state.
    pub fn true_swarm(&self) -> SwarmEstimate {
        SwarmEstimate::exact(&self.attackers)
    }

    /// The protected area.
    pub fn protected(&self) -> &Disk {
        &self.context.protected
    }
}

impl MissionContext {
    /// The mission facts of `scenario` started at `start`.
    pub fn of(scenario: &Scenario, start: &InitialState) -> Self {
        MissionContext {
            team_size: start.defenders.len(),
            protected: scenario.protected,
            safe: start.safe,
            obstacles: start.obstacles.clone(),
            model: scenario.model.clone(),
            defender_limits: scenario.defender_limits,
            attacker_limits: scenario.attacker_limits,
            plant: scenario.plant,
            chain_start: 0,
        }
    }
}

/// θ_i(0) per defender: the start formation for all, or the "without negotiation"
/// perturbation when [`WorldOptions::perturb_estimates`] is set.
pub fn initial_estimates(
    start: &InitialState,
    seed: u64,
    options: &WorldOptions,
    ctx: &MissionContext,
) -> Vec<Formation> {
    let mut estimates = vec![start.formation; start.defenders.len()];
    if let Some(fraction) = options.perturb_estimates {
        perturb(&mut estimates, fraction, ctx, &mut mission_rng(seed, PERTURB_STREAM));
    }
    estimates
}

/// SPEC.md §9 "without negotiation": p_c equal, φ, ζ, β perturbed by ± `fraction` of their ranges.
fn perturb(estimates: &mut [Formation], fraction: f64, ctx: &MissionContext, rng: &mut impl Rng) {
    let b = &ctx.model.formation_bounds;
    let protected = ctx.protected.centre;
    for theta in estimates.iter_mut() {
        let mut t = *theta;
        t.heading += rng.random_range(-1.0..=1.0) * fraction * 2.0 * std::f64::consts::PI;
        t.chord += rng.random_range(-1.0..=1.0) * fraction * (b.chord_max - b.chord_min);
        t.opening += rng.random_range(-1.0..=1.0) * fraction * (b.opening_max - b.opening_min);
        *theta = b.clip(t, protected);
    }
}
