//! One defender's decision and negotiation, as a stage object: the same code runs for
//! every defender inside the in-process [`World`](super::World) and in each defender
//! process of the constellation (SPEC.md §9 step order).
//!
//! ```text
//! observation(k) --decide--> rate a_i, Estimate_i(k) out
//! received Estimate_j(k) --negotiate--> θ_i(k+1), slot p_i*(k+1), v_i*
//! ```

use crate::formation::{Deployment, Formation, FormationRate};
use crate::math::Vec2;
use crate::negotiation::{EstimateMessage, within_comm_radius};

use super::phase::Phase;
use super::stages::{self, DefenderStrategy, GuidingShape, MissionContext, Observation};

/// What defender i decided at step k after negotiating.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DefenderDecision {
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
        match (self.last_phase, observation.phase) {
            (Phase::Defending, Phase::Guiding) => {
                self.guiding = Some(GuidingShape { swarm_radius: observation.swarm.radius });
            }
            (Phase::Guiding, Phase::Defending) => self.guiding = None,
            _ => {}
        }
        self.last_phase = observation.phase;
        let n = ctx.team_size;
        let radius = observation.swarm.radius;
        let before = stages::deployment_of(&self.theta, radius, self.guiding.as_ref(), n, &ctx.model);
        let rate = match observation.phase {
            Phase::Defending => ctx.model.action_bounds.clip(proposed),
            Phase::Guiding => stages::guiding_rate(&self.theta, &before, &observation.swarm, ctx),
        };
        let message = stages::estimate_message(self.index, &self.theta, &observation.defenders, ctx.model.comm_radius);
        self.pending = Some(Pending { rate, before, swarm_radius: radius, neighbour_count: message.neighbour_count });
        message
    }

    /// Step k, second half: θ_i(k+1) from the messages that arrived (only those of
    /// neighbours within r_com; the caller drops lost ones), then the slot target.
    pub fn negotiate(&mut self, received: &[EstimateMessage], ctx: &MissionContext) -> DefenderDecision {
        let p = self.pending.take().expect("DefenderStage::negotiate before decide");
        let next = stages::next_estimate(&self.theta, &p.rate, p.neighbour_count, received, ctx);
        let after = stages::deployment_of(&next, p.swarm_radius, self.guiding.as_ref(), ctx.team_size, &ctx.model);
        let (slot, slot_velocity) = stages::slot_target(self.index, &p.before, &after, ctx);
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
    messages
        .iter()
        .filter(|m| m.sender != receiver)
        .filter(|m| within_comm_radius(observation.defenders[m.sender].position, me, comm_radius))
        .filter(|m| delivered(m.sender))
        .copied()
        .collect()
}
