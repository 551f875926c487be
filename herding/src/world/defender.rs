//! One defender's decision and negotiation, as a stage object: the same code runs for
//! every defender inside the in-process [`World`](super::World) and in each defender
//! process of the constellation (SPEC.md §9 step order).
//!
//! ```text
//! observation(k) --decide--> rate a_i, Estimate_i(k) out
//! received Estimate_j(k) --negotiate--> θ_i(k+1), slot p_i*(k+1), v_i*
//! ```

use std::collections::VecDeque;

use crate::formation::{Deployment, Formation, FormationRate};
use crate::math::Vec2;
use crate::metrics::mean_formation;
use crate::negotiation::{EstimateMessage, within_comm_radius};

use super::phase::Phase;
use super::shared_work::SharedWork;
use super::stages::{self, DefenderStrategy, GuidingShape, MissionContext, Observation};

/// What defender i decided at step k after negotiating.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DefenderDecision {
    /// i, the deciding defender (0-based).
    pub defender: usize,
    /// p_i*(k+1)
    pub slot: Vec2,
    /// v_i*, norm-clipped to v_d
    pub slot_velocity: Vec2,
    /// a_i as executed (clipped)
    pub rate: FormationRate,
    /// θ_i(k+1)
    pub theta_next: Formation,
}

/// The state one defender keeps between steps.
#[derive(Clone, Debug, PartialEq)]
pub struct DefenderStage {
    /// i, this defender's index (0-based).
    pub index: usize,
    /// θ_i(k)
    pub theta: Formation,
    /// What it froze when guiding started (None while defending).
    pub guiding: Option<GuidingShape>,
    last_phase: Phase,
    /// This step's values between `decide` and `negotiate`.
    pending: Option<Pending>,
}

#[derive(Clone, Copy, Debug, PartialEq)]
struct Pending {
    rate: FormationRate,
    before: Deployment,
    swarm_radius: f64,
    neighbour_count: usize,
}

impl DefenderStage {
    /// Defender `index` starting from the estimate `theta`.
    pub fn new(index: usize, theta: Formation) -> Self {
        Self { index, theta, guiding: None, last_phase: Phase::Defending, pending: None }
    }

    /// Step k, first half: phase bookkeeping, the rate a_i (the strategy while defending,
    /// the velocity obstacle while guiding) and the estimate message to send.
    pub fn decide(
        &mut self,
        observation: &Observation,
        strategy: &mut dyn DefenderStrategy,
        ctx: &MissionContext,
    ) -> EstimateMessage {
        let proposed = match observation.phase {
            Phase::Defending => strategy.decide(self.index, observation, &self.theta),
            Phase::Guiding => FormationRate::default(),
        };
        self.decide_with(observation, proposed, ctx)
    }

    /// As [`decide`](Self::decide), with the strategy's rate for this defender already
    /// known (`proposed`, used only while defending): the in-process World asks the
    /// strategy once for the whole team ([`DefenderStrategy::decide_team`]).
    pub fn decide_with(
        &mut self,
        observation: &Observation,
        proposed: FormationRate,
        ctx: &MissionContext,
    ) -> EstimateMessage {
        let defenders = &observation.defenders;
        let neighbour_count =
            stages::estimate_message(self.index, &self.theta, defenders, ctx.model.comm_radius).neighbour_count;
        self.decide_in_team(observation, proposed, neighbour_count, ctx, &mut SharedWork::default())
    }

    /// As [`decide_with`](Self::decide_with) inside a team that shares its work
    /// ([`SharedWork`], one per step) and knows d_i, this defender's `neighbour_count`
    /// within r_com by the observed positions ([`crate::negotiation::neighbour_table`]):
    /// the same message and the same pending values, to the last bit.
    pub fn decide_in_team(
        &mut self,
        observation: &Observation,
        proposed: FormationRate,
        neighbour_count: usize,
        ctx: &MissionContext,
        shared: &mut SharedWork,
    ) -> EstimateMessage {
        match (self.last_phase, observation.phase) {
            (Phase::Defending, Phase::Guiding) => {
                self.guiding = Some(GuidingShape::frozen(observation.swarm.radius));
            }
            (Phase::Guiding, Phase::Defending) => self.guiding = None,
            _ => {}
        }
        self.last_phase = observation.phase;
        let (before, guiding_rate) = shared.before(&self.theta, self.guiding.as_ref(), observation, ctx);
        let rate = match (observation.phase, guiding_rate) {
            (Phase::Guiding, Some(rate)) => rate,
            _ => ctx.model.action_bounds.clip(proposed),
        };
        let swarm_radius = observation.swarm.radius;
        self.pending = Some(Pending { rate, before, swarm_radius, neighbour_count });
        EstimateMessage { sender: self.index, theta: self.theta, neighbour_count }
    }

    /// Re-opens this defender's guiding loop toward a later swarm, or closes it again
    /// (`None`); no effect while defending.
    pub fn reopen(&mut self, reopening: Option<super::stages::Reopening>) {
        if let Some(shape) = &mut self.guiding {
            shape.reopened = reopening;
        }
    }

    /// Step k, second half: θ_i(k+1) from the messages that arrived (only those of
    /// neighbours within r_com; the caller drops lost ones), then the slot target.
    pub fn negotiate(&mut self, received: &[EstimateMessage], ctx: &MissionContext) -> DefenderDecision {
        self.negotiate_in_team(received, ctx, &mut SharedWork::default())
    }

    /// As [`negotiate`](Self::negotiate) inside a team that shares its work
    /// ([`SharedWork`], the step's one); the same decision to the last bit.
    pub fn negotiate_in_team(
        &mut self,
        received: &[EstimateMessage],
        ctx: &MissionContext,
        shared: &mut SharedWork,
    ) -> DefenderDecision {
        let p = self.pending.take().expect("DefenderStage::negotiate before decide");
        let next = stages::next_estimate(&self.theta, &p.rate, p.neighbour_count, received, ctx);
        let after = shared.deployment_after(&next, p.swarm_radius, self.guiding.as_ref(), ctx);
        let (slot, slot_velocity) = shared.slot_target(self.index, &p.before, &after, ctx);
        self.theta = next;
        DefenderDecision { defender: self.index, slot, slot_velocity, rate: p.rate, theta_next: next }
    }
}

/// The messages defender `receiver` hears this step: senders within r_com of it
/// (by the observed positions) whose link delivered.
pub fn received_by(
    receiver: usize,
    messages: &[EstimateMessage],
    observation: &Observation,
    comm_radius: f64,
    mut delivered: impl FnMut(usize) -> bool,
) -> Vec<EstimateMessage> {
    let me = observation.defenders[receiver].position;
    let mut received = Vec::with_capacity(messages.len());
    received.extend(
        messages
            .iter()
            .filter(|m| m.sender != receiver)
            .filter(|m| within_comm_radius(observation.defenders[m.sender].position, me, comm_radius))
            .filter(|m| delivered(m.sender))
            .copied(),
    );
    received
}

/// The messages defender i hears in a step without faults, from its row `neighbours` of
/// the step's [`neighbour_table`](crate::negotiation::neighbour_table)
/// (`messages_by_sender[j]` is defender j's message): each neighbour's message, in index
/// order, whose link delivered. Measured on the observed positions, the row gives what
/// [`received_by`] gives, without measuring a pair again; the messages go into `received`
/// (cleared first), so that a team step reuses one buffer.
pub fn received_from(
    neighbours: &[usize],
    messages_by_sender: &[EstimateMessage],
    mut delivered: impl FnMut(usize) -> bool,
    received: &mut Vec<EstimateMessage>,
) {
    received.clear();
    received.extend(neighbours.iter().filter(|&&j| delivered(j)).map(|&j| messages_by_sender[j]));
}

/// The θ_i a restarted defender rejoins with: the mean of the estimates its neighbours
/// sent at the step it rejoins ([`mean_formation`]), or θ_i(0) if none arrived.
pub fn rejoin_estimate(arrived: &[EstimateMessage], initial: Formation) -> Formation {
    let thetas: Vec<Formation> = arrived.iter().map(|m| m.theta).collect();
    if thetas.is_empty() { initial } else { mean_formation(&thetas) }
}

/// The estimates a defender has heard at its latest steps, kept as far back as its
/// longest incoming link delay: on a link d steps late, step k hears the estimate its
/// sender sent at step k − d. The in-process World keeps one for the whole team, a
/// defender process one for itself, so that both pick the same estimates.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct EstimateHistory {
    /// (step, the estimates of that step by sender), oldest first.
    steps: VecDeque<(u32, Vec<EstimateMessage>)>,
    /// The longest delay the history serves, steps.
    horizon: u32,
}

impl EstimateHistory {
    /// An empty history for links at most `horizon` steps late.
    pub fn new(horizon: u32) -> Self {
        Self { steps: VecDeque::new(), horizon }
    }

    /// Records the estimates of `step` (the newest) and forgets those older than the
    /// horizon.
    pub fn record(&mut self, step: u32, estimates: Vec<EstimateMessage>) {
        self.steps.push_back((step, estimates));
        while self.steps.front().is_some_and(|(s, _)| s + self.horizon < step) {
            self.steps.pop_front();
        }
    }

    /// The longest delay it serves, steps.
    pub fn horizon(&self) -> u32 {
        self.horizon
    }

    /// The steps held.
    pub fn len(&self) -> usize {
        self.steps.len()
    }

    /// Whether nothing is held.
    pub fn is_empty(&self) -> bool {
        self.steps.is_empty()
    }

    /// What `receiver` hears at `step` from each other defender of a team of `team_size`,
    /// in sender order: the estimate sent at `step − delay(sender)`, if it was sent and
    /// that step is not before `not_before` (the first step the receiver was there to
    /// hear it).
    pub fn due(
        &self,
        receiver: usize,
        step: u32,
        team_size: usize,
        not_before: u32,
        delay: impl Fn(usize) -> u32,
    ) -> Vec<EstimateMessage> {
        let sent_at = |s: u32, sender: usize| {
            let (_, estimates) = self.steps.iter().find(|(at, _)| *at == s)?;
            estimates.iter().find(|m| m.sender == sender).copied()
        };
        (0..team_size)
            .filter(|&j| j != receiver)
            .filter_map(|j| step.checked_sub(delay(j)).filter(|&s| s >= not_before).and_then(|s| sent_at(s, j)))
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dynamics::Robot;
    use crate::math::vec2;
    use crate::scenario::Scenario;
    use crate::sensing::SwarmEstimate;
    use crate::world::{MissionContext, START_STREAM, mission_rng};

    /// The context and start formation of the train scenario's mission with seed 3.
    fn mission() -> (MissionContext, Formation, Vec<Robot>) {
        let scenario = Scenario::builtin("train").unwrap();
        let start = scenario.sample_start(&mut mission_rng(3, START_STREAM), None, None);
        (MissionContext::of(&scenario, &start), start.formation, start.defenders)
    }

    fn observation(defenders: &[Robot], phase: Phase) -> Observation {
        let attacker = Robot { position: vec2(20.0, 3.0), velocity: vec2(-1.0, 0.0) };
        Observation {
            step: 0,
            defenders: defenders.to_vec(),
            swarm: SwarmEstimate {
                attackers: vec![attacker],
                centre: attacker.position,
                velocity: attacker.velocity,
                radius: 1.5,
            },
            surrounded: phase == Phase::Guiding,
            phase,
        }
    }

    /// Always asks for the same rate, and counts how often it was asked.
    struct Asks(FormationRate, usize);

    impl DefenderStrategy for Asks {
        fn reset(&mut self, _context: &MissionContext) {}
        fn decide(&mut self, _defender: usize, _observation: &Observation, _own: &Formation) -> FormationRate {
            self.1 += 1;
            self.0
        }
    }

    fn fast() -> FormationRate {
        FormationRate { centroid_velocity: vec2(10.0, 0.0), heading_rate: 5.0, chord_rate: -3.0, opening_rate: 9.0 }
    }

    #[test]
    fn while_defending_the_strategy_decides_and_its_rate_is_clipped_to_the_action_box() {
        let (ctx, theta, defenders) = mission();
        let mut stage = DefenderStage::new(2, theta);
        let mut strategy = Asks(fast(), 0);
        let message = stage.decide(&observation(&defenders, Phase::Defending), &mut strategy, &ctx);
        assert_eq!((message.sender, message.theta, strategy.1), (2, theta, 1));
        let decision = stage.negotiate(&[], &ctx);
        let bounds = ctx.model.action_bounds;
        assert_eq!(decision.rate, bounds.clip(fast()));
        assert!((decision.rate.centroid_velocity.norm() - bounds.centroid_speed).abs() < 1e-12);
        assert_eq!(decision.theta_next, stage.theta, "θ_i(k+1) is kept for the next step");
        assert_ne!(decision.theta_next, theta, "the clipped rate moved θ_i");
    }

    #[test]
    fn while_guiding_the_strategy_is_not_asked_and_the_shape_is_frozen_at_the_switch() {
        let (ctx, theta, defenders) = mission();
        let mut stage = DefenderStage::new(0, theta);
        let mut strategy = Asks(fast(), 0);
        let mut guiding = observation(&defenders, Phase::Guiding);
        stage.decide(&guiding, &mut strategy, &ctx);
        assert_eq!(strategy.1, 0, "a guiding step never consults the strategy");
        assert_eq!(stage.guiding, Some(GuidingShape::frozen(1.5)));
        let decision = stage.negotiate(&[], &ctx);
        assert_eq!((decision.rate.heading_rate, decision.rate.chord_rate, decision.rate.opening_rate), (0.0, 0.0, 0.0));
        // The swarm radius the deployment uses stays the one of the switch.
        guiding.swarm.radius = 4.0;
        stage.decide(&guiding, &mut strategy, &ctx);
        stage.negotiate(&[], &ctx);
        assert_eq!(stage.guiding, Some(GuidingShape::frozen(1.5)));
        // Back to defending: the frozen shape is dropped and the strategy decides again.
        stage.decide(&observation(&defenders, Phase::Defending), &mut strategy, &ctx);
        assert_eq!((stage.guiding, strategy.1), (None, 1));
    }

    #[test]
    fn deciding_with_a_known_rate_is_deciding_with_the_strategy() {
        let (ctx, theta, defenders) = mission();
        let observed = observation(&defenders, Phase::Defending);
        let (mut a, mut b) = (DefenderStage::new(1, theta), DefenderStage::new(1, theta));
        assert_eq!(a.decide(&observed, &mut Asks(fast(), 0), &ctx), b.decide_with(&observed, fast(), &ctx));
        assert_eq!(a.negotiate(&[], &ctx), b.negotiate(&[], &ctx));
    }

    #[test]
    #[should_panic(expected = "negotiate before decide")]
    fn negotiating_before_deciding_is_a_bug() {
        let (ctx, theta, _) = mission();
        DefenderStage::new(0, theta).negotiate(&[], &ctx);
    }

    #[test]
    fn a_defender_hears_only_its_delivered_neighbours_within_r_com() {
        let (ctx, theta, _) = mission();
        let at = |x: f64| Robot { position: vec2(x, 0.0), velocity: Vec2::zeros() };
        let defenders = [at(0.0), at(3.0), at(4.9), at(5.1), at(30.0)];
        let observed = observation(&defenders, Phase::Defending);
        let messages: Vec<EstimateMessage> =
            (0..5).map(|j| stages::estimate_message(j, &theta, &defenders, ctx.model.comm_radius)).collect();
        assert_eq!(messages.iter().map(|m| m.neighbour_count).collect::<Vec<_>>(), vec![2, 3, 3, 2, 0]);
        let heard: Vec<usize> = received_by(0, &messages, &observed, 5.0, |_| true).iter().map(|m| m.sender).collect();
        assert_eq!(heard, vec![1, 2], "itself, 5.1 m and 30 m away are not heard");
        let heard: Vec<usize> =
            received_by(0, &messages, &observed, 5.0, |from| from != 2).iter().map(|m| m.sender).collect();
        assert_eq!(heard, vec![1], "a lost packet removes its sender");
    }

    #[test]
    fn a_neighbour_table_row_hears_what_the_observed_positions_hear() {
        let (ctx, theta, _) = mission();
        let at = |x: f64, y: f64| Robot { position: vec2(x, y), velocity: Vec2::zeros() };
        let defenders = [at(0.0, 0.0), at(3.0, 1.0), at(4.9, 0.0), at(5.1, 0.0), at(30.0, 2.0), at(2.0, -4.0)];
        let observed = observation(&defenders, Phase::Defending);
        let positions: Vec<Vec2> = defenders.iter().map(|d| d.position).collect();
        let table = crate::negotiation::neighbour_table(&positions, ctx.model.comm_radius);
        let messages: Vec<EstimateMessage> = (0..defenders.len())
            .map(|j| stages::estimate_message(j, &theta, &defenders, ctx.model.comm_radius))
            .collect();
        let senders = |m: &[EstimateMessage]| m.iter().map(|m| m.sender).collect::<Vec<_>>();
        let mut received = vec![messages[4]]; // a stale buffer is cleared
        for (i, row) in table.iter().enumerate() {
            for lost in [None, Some(1), Some(2)] {
                let delivered = |from: usize| Some(from) != lost;
                received_from(row, &messages, delivered, &mut received);
                let by_positions = received_by(i, &messages, &observed, ctx.model.comm_radius, delivered);
                assert_eq!(senders(&received), senders(&by_positions), "defender {i}, lost {lost:?}");
            }
        }
        received_from(&table[0], &messages, |_| true, &mut received);
        assert_eq!(senders(&received), vec![1, 2, 5], "the test hears someone");
    }

    #[test]
    fn a_team_sharing_its_work_decides_what_each_defender_decides_alone() {
        let (ctx, theta, defenders) = mission();
        let n = defenders.len();
        let other = Formation { chord: theta.chord + 0.3, heading: theta.heading - 0.2, ..theta };
        // Runs of one estimate, another, and the first again (the work is shared only
        // with the defender before).
        let thetas: Vec<Formation> = (0..n).map(|i| if (3..5).contains(&i) { other } else { theta }).collect();
        let mut alone: Vec<DefenderStage> = thetas.iter().enumerate().map(|(i, &t)| DefenderStage::new(i, t)).collect();
        let mut team = alone.clone();
        let bits = |x: &dyn std::fmt::Debug| format!("{x:?}");
        for (step, phase) in
            [Phase::Defending, Phase::Guiding, Phase::Guiding, Phase::Defending].into_iter().enumerate()
        {
            let observed = observation(&defenders, phase);
            let neighbours = crate::negotiation::neighbour_table(
                &defenders.iter().map(|d| d.position).collect::<Vec<_>>(),
                ctx.model.comm_radius,
            );
            let mut shared = SharedWork::default();
            let mut sent = Vec::new();
            for (a, t) in alone.iter_mut().zip(&mut team) {
                let by_itself = a.decide_with(&observed, fast(), &ctx);
                let in_team = t.decide_in_team(&observed, fast(), neighbours[t.index].len(), &ctx, &mut shared);
                assert_eq!(bits(&by_itself), bits(&in_team), "step {step}, defender {}: message", a.index);
                sent.push(by_itself);
            }
            for (a, t) in alone.iter_mut().zip(&mut team) {
                let received = received_by(a.index, &sent, &observed, ctx.model.comm_radius, |_| true);
                let by_itself = a.negotiate(&received, &ctx);
                let in_team = t.negotiate_in_team(&received, &ctx, &mut shared);
                assert_eq!(bits(&by_itself), bits(&in_team), "step {step}, defender {}: decision", a.index);
            }
            assert_eq!(bits(&alone), bits(&team), "step {step}: the stages");
        }
        assert_ne!(alone[2].theta, alone[3].theta, "the two estimates stayed apart");
    }
}
