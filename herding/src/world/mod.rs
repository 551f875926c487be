//! The in-process world: one mission (defending, then guiding), stepped in the order
//! of SPEC.md §9 by calling the pure [`stages`].
//!
//! ```text
//! let start = scenario.sample_start(&mut rng, None, None);
//! let mut world = World::new(&scenario, start, seed, WorldOptions::default());
//! while world.outcome.is_none() { world.step(&mut strategy, &mut PerfectLinks); }
//! ```

pub mod phase;
pub mod record;
pub mod stages;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::attackers::AttackerParams;
use crate::connectivity::{ProtectedGraph, communication_graph_connected};
use crate::dynamics::Robot;
use crate::formation::Formation;
use crate::geometry::Disk;
use crate::math::Vec2;
use crate::negotiation::EstimateMessage;
use crate::scenario::{InitialState, Scenario};
use crate::sensing::{Navigation, SwarmEstimate};

pub use phase::{Phase, PhaseEvent, PhaseTracker};
pub use record::{MissionSummary, StepRecord};
pub use stages::{DefenderStrategy, GuidingShape, LinkDelivery, MissionContext, Observation, PerfectLinks};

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

/// Options of one mission that are not part of the scenario.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WorldOptions {
    /// End on the first true "surrounded" (training episodes) instead of running the guiding phase.
    pub end_on_surround: bool,
    /// "Without negotiation" starts (SPEC.md §9): p_c equal, the other components of each θ_i
    /// perturbed uniformly by ± this fraction of each parameter's range. `None`: all equal.
    pub perturb_estimates: Option<f64>,
}

impl Default for WorldOptions {
    fn default() -> Self {
        Self { end_on_surround: false, perturb_estimates: None }
    }
}

/// Stream numbers of the ChaCha generator: the start, the sensing noise, the estimate perturbation.
pub const START_STREAM: u64 = 0;
pub const SENSING_STREAM: u64 = 1;
pub const PERTURB_STREAM: u64 = 2;

/// The seeded generator of one stream of a mission.
pub fn mission_rng(seed: u64, stream: u64) -> ChaCha8Rng {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(stream);
    rng
}

/// Running totals of a mission's safety metrics.
#[derive(Clone, Copy, Debug, PartialEq, Default, Serialize, Deserialize)]
pub struct SafetyTotals {
    pub barrier_crossings: u32,
    pub obstacle_penetrations: u32,
    /// Minimum inter-defender distance over the mission, m.
    pub min_defender_distance: f64,
    /// Steps on which the communication graph was connected.
    pub connected_steps: u32,
}

/// One mission in one process. All fields are public so that tools and tests can look in.
pub struct World {
    pub context: MissionContext,
    pub attacker_params: AttackerParams,
    pub defenders: Vec<Robot>,
    pub attackers: Vec<Robot>,
    /// θ_i per defender (policy scale).
    pub estimates: Vec<Formation>,
    /// What each defender froze when guiding started.
    pub guiding_shapes: Vec<Option<GuidingShape>>,
    pub navigation: Navigation,
    pub graph: ProtectedGraph,
    pub tracker: PhaseTracker,
    /// Steps taken so far.
    pub step: u32,
    pub outcome: Option<Outcome>,
    /// First step at which the true state was surrounded.
    pub first_surround_step: Option<u32>,
    pub totals: SafetyTotals,
    pub options: WorldOptions,
    /// The latest step's record (None before the first step).
    pub last: Option<StepRecord>,
    rng: ChaCha8Rng,
}

impl World {
    /// A world at the start `start` of `scenario`; `seed` seeds the sensing noise.
    pub fn new(scenario: &Scenario, start: InitialState, seed: u64, options: WorldOptions) -> Self {
        let model = scenario.model.clone();
        let n = start.defenders.len();
        let context = MissionContext {
            team_size: n,
            protected: scenario.protected,
            safe: start.safe,
            obstacles: start.obstacles.clone(),
            model,
            defender_limits: scenario.defender_limits,
            attacker_limits: scenario.attacker_limits,
        };
        let navigation = Navigation::new(
            context.model.sensing,
            context.model.env_scale,
            context.protected.centre,
            context.model.dt,
            start.attackers.len(),
        );
        let mut estimates = vec![start.formation; n];
        if let Some(fraction) = options.perturb_estimates {
            perturb(&mut estimates, fraction, &context, &mut mission_rng(seed, PERTURB_STREAM));
        }
        Self {
            tracker: PhaseTracker::new(context.model.guiding.reopen_after_steps),
            attacker_params: start.attacker_params,
            defenders: start.defenders,
            attackers: start.attackers,
            estimates,
            guiding_shapes: vec![None; n],
            navigation,
            graph: ProtectedGraph::default(),
            step: 0,
            outcome: None,
            first_surround_step: None,
            totals: SafetyTotals { min_defender_distance: f64::INFINITY, ..SafetyTotals::default() },
            options,
            last: None,
            rng: mission_rng(seed, SENSING_STREAM),
            context,
        }
    }

    /// The observation stage: measure, filter, evaluate the flag, update the phase.
    pub fn observe(&mut self) -> (Observation, PhaseEvent) {
        let swarm = self.navigation.observe(&mut self.rng, &self.attackers);
        let estimated: Vec<Vec2> = swarm.attackers.iter().map(|a| a.position).collect();
        let flag = stages::surrounded_flag(&self.defenders, &estimated, &self.context.model);
        let event = self.tracker.update(flag);
        let observation = Observation {
            step: self.step,
            defenders: self.defenders.clone(),
            swarm,
            surrounded: flag,
            phase: self.tracker.phase,
        };
        (observation, event)
    }

    /// One step in the order of SPEC.md §9; sets [`World::outcome`] when the mission ends.
    pub fn step(&mut self, strategy: &mut dyn DefenderStrategy, links: &mut dyn LinkDelivery) -> &StepRecord {
        debug_assert!(self.outcome.is_none(), "stepping a finished mission");
        let ctx = &self.context;
        let n = ctx.team_size;
        let (observation, event) = self.observe();
        let ctx = &self.context;

        // Each defender: phase bookkeeping, rate, deployment before the update.
        match event {
            PhaseEvent::StartGuiding => {
                let shape = GuidingShape { swarm_radius: observation.swarm.radius };
                self.guiding_shapes.iter_mut().for_each(|s| *s = Some(shape));
            }
            PhaseEvent::Reopen => self.guiding_shapes.iter_mut().for_each(|s| *s = None),
            PhaseEvent::Stay => {}
        }
        let radius = observation.swarm.radius;
        let before: Vec<_> = (0..n)
            .map(|i| stages::deployment_of(&self.estimates[i], radius, self.guiding_shapes[i].as_ref(), n, &ctx.model))
            .collect();
        let rates: Vec<_> = (0..n)
            .map(|i| match observation.phase {
                Phase::Defending => {
                    ctx.model.action_bounds.clip(strategy.decide(i, &observation, &self.estimates[i]))
                }
                Phase::Guiding => stages::guiding_rate(&self.estimates[i], &before[i], &observation.swarm, ctx),
            })
            .collect();

        // Negotiation: θ_j(k) exchanged over the links that deliver, then θ_i(k+1).
        let messages: Vec<EstimateMessage> = (0..n)
            .map(|j| stages::estimate_message(j, &self.estimates[j], &self.defenders, ctx.model.comm_radius))
            .collect();
        let positions: Vec<Vec2> = self.defenders.iter().map(|d| d.position).collect();
        let mut next = Vec::with_capacity(n);
        for i in 0..n {
            let received: Vec<EstimateMessage> = messages
                .iter()
                .filter(|m| m.sender != i)
                .filter(|m| (positions[m.sender] - positions[i]).norm() <= ctx.model.comm_radius)
                .filter(|m| links.delivered(self.step, m.sender, i))
                .copied()
                .collect();
            next.push(stages::next_estimate(&self.estimates[i], &rates[i], messages[i].neighbour_count, &received, ctx));
        }

        // Slots from each defender's own θ_i(k) and θ_i(k+1).
        let mut slot_positions = Vec::with_capacity(n);
        let mut slot_velocities = Vec::with_capacity(n);
        for i in 0..n {
            let after = stages::deployment_of(&next[i], radius, self.guiding_shapes[i].as_ref(), n, &ctx.model);
            let (p, v) = stages::slot_target(i, &before[i], &after, ctx);
            slot_positions.push(p);
            slot_velocities.push(v);
        }
        self.estimates = next;

        // Controller, then plant, then the outcome on the true state.
        let terms = stages::control_commands(&self.defenders, &slot_positions, &slot_velocities, &mut self.graph, ctx);
        let commands: Vec<Vec2> = terms.iter().map(|t| t.total()).collect();
        let report =
            stages::plant_step(&mut self.defenders, &mut self.attackers, &commands, &self.attacker_params, ctx);
        let truth = stages::check_outcome(&self.defenders, &self.attackers, ctx);
        self.step += 1;
        if truth.surrounded && self.first_surround_step.is_none() {
            self.first_surround_step = Some(self.step);
        }
        let record = record::StepRecord::measure(self, &observation, &rates, &slot_positions, &report, &truth);
        self.accumulate(&record, &report);
        self.outcome = self.decide_outcome(&truth, &record);
        self.last = Some(record);
        self.last.as_ref().expect("just set")
    }

    /// Runs until the mission ends; returns the outcome.
    pub fn run(&mut self, strategy: &mut dyn DefenderStrategy, links: &mut dyn LinkDelivery) -> Outcome {
        strategy.reset(&self.context);
        while self.outcome.is_none() {
            self.step(strategy, links);
        }
        self.outcome.expect("loop ends with an outcome")
    }

    fn accumulate(&mut self, record: &StepRecord, report: &stages::PlantReport) {
        self.totals.barrier_crossings += report.barrier_crossings;
        self.totals.obstacle_penetrations += report.obstacle_penetrations;
        self.totals.min_defender_distance = self.totals.min_defender_distance.min(record.min_defender_distance);
        let positions: Vec<Vec2> = self.defenders.iter().map(|d| d.position).collect();
        if communication_graph_connected(&positions, self.context.model.comm_radius) {
            self.totals.connected_steps += 1;
        }
    }

    fn decide_outcome(&self, truth: &stages::TrueOutcome, record: &StepRecord) -> Option<Outcome> {
        let model = &self.context.model;
        if truth.breach {
            Some(Outcome::Breach)
        } else if truth.surrounded && self.options.end_on_surround {
            Some(Outcome::Surrounded)
        } else if truth.surrounded
            && self.tracker.phase == Phase::Guiding
            && (record.true_swarm_centre - self.context.safe.centre).norm() <= self.context.safe.radius
        {
            Some(Outcome::Delivered)
        } else if self.tracker.defending_steps >= model.defending_limit || self.step >= model.mission_limit {
            Some(Outcome::Timeout)
        } else {
            None
        }
    }

    /// The summary of the mission so far.
    pub fn summary(&self) -> MissionSummary {
        MissionSummary::of(self)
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
