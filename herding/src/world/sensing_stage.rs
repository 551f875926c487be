//! The navigation system as a stage object (SPEC.md §4, §6): measure with noise, filter,
//! evaluate the "surrounded" flag from the estimates and track the team phase (guiding
//! starts on the flag and lasts while the estimated loop holds the swarm). The
//! in-process World and the constellation's sensing process run this same object.

use rand_chacha::ChaCha8Rng;

use crate::dynamics::Robot;
use crate::math::Vec2;
use crate::sensing::Navigation;

use super::phase::{Phase, PhaseEvent, PhaseTracker};
use super::stages::{MissionContext, Observation, loop_holds, surrounded_flag};
use super::{SENSING_STREAM, mission_rng};

/// Navigation filter, its noise generator and the phase tracker.
#[derive(Clone, Debug)]
pub struct SensingStage {
    /// The noisy attacker measurements and, when on, their Kalman filters: the swarm estimate.
    pub navigation: Navigation,
    /// The team phase, fed this stage's "surrounded" flag every step.
    pub tracker: PhaseTracker,
    rng: ChaCha8Rng,
}

impl SensingStage {
    /// The sensing of a mission seeded with `seed` for `attackers` attackers.
    pub fn new(ctx: &MissionContext, attackers: usize, seed: u64) -> Self {
        let m = &ctx.model;
        Self {
            navigation: Navigation::new(m.sensing, m.env_scale, ctx.protected.centre, m.dt, attackers),
            tracker: PhaseTracker::new(m.guiding.reopen_after_steps),
            rng: mission_rng(seed, SENSING_STREAM),
        }
    }

    /// Observation(k) of the true state at step `step`, and what the phase did.
    pub fn observe(
        &mut self,
        step: u32,
        defenders: &[Robot],
        attackers: &[Robot],
        ctx: &MissionContext,
    ) -> (Observation, PhaseEvent) {
        let swarm = self.navigation.observe(&mut self.rng, attackers);
        self.broadcast(step, defenders, swarm, ctx)
    }

    /// Observation(k) during a sensor dropout: the attackers are not measured, their
    /// estimates are predicted one step ([`Navigation::predict`]); the defenders' own states
    /// are still known exactly (SPEC.md §4), and the flag and the phase are evaluated as on
    /// any step. `None` before the first measurement, when there is nothing to predict from.
    pub fn predict(
        &mut self,
        step: u32,
        defenders: &[Robot],
        ctx: &MissionContext,
    ) -> Option<(Observation, PhaseEvent)> {
        let swarm = self.navigation.predict()?;
        Some(self.broadcast(step, defenders, swarm, ctx))
    }

    /// The flag from the estimates, the phase update and the observation to broadcast.
    fn broadcast(
        &mut self,
        step: u32,
        defenders: &[Robot],
        swarm: crate::sensing::SwarmEstimate,
        ctx: &MissionContext,
    ) -> (Observation, PhaseEvent) {
        let estimated: Vec<Vec2> = swarm.attackers.iter().map(|a| a.position).collect();
        let flag = surrounded_flag(defenders, &estimated, &ctx.model);
        // The flag starts guiding; while guiding, what keeps it is that the estimated loop
        // holds the swarm (SPEC.md §6, `stages::loop_holds`).
        let held = match self.tracker.phase {
            Phase::Defending => flag,
            Phase::Guiding => flag || loop_holds(defenders, &estimated, &self.navigation.position_sigmas(), &ctx.model),
        };
        let event = self.tracker.update(held);
        let observation =
            Observation { step, defenders: defenders.to_vec(), swarm, surrounded: flag, phase: self.tracker.phase };
        (observation, event)
    }
}
