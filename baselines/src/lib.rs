//! # herding-baselines
//!
//! The three methods the paper compares against (its Fig. 8), none with public code,
//! reconstructed from `notes/baselines.md`:
//!
//! - [`voronoi`]: Voronoi area-minimisation pursuit with one guard per attacker (Deng &
//!   Kong 2020);
//! - [`satellite`]: satellite-like orbits that compress each attacker's reachable area
//!   (Chen et al. 2024, T-ASE), reconstructed from one paragraph;
//! - [`mpc`]: a regular polygon of defenders around each attacker's predicted position,
//!   tracked by a per-defender model-predictive controller (Chen et al. 2024, RA-L), its
//!   quadratic programme solved by `clarabel`.
//!
//! Each is a defending-phase controller on the **true** attacker states (the paper's
//! protocol; the formation method sees the noisy estimates). When its own capture or
//! encirclement condition holds, the [`driver`] hands over to a guiding phase
//! ([`handover`]): by default each group escorts its attacker to the safe area
//! ([`handover::EscortGuiding`]); the notes' rigid translation of the captured
//! configuration ([`handover::RigidGuiding`]) loses the attackers in this world (RESULTS.md
//! §9). Every parameter sits in one config struct per method ([`BaselineConfig`]).
//!
//! ```text
//! driver.step(world):  observe -> captured? / holds? (phase tracker)
//!                      -> defending: the baseline's u_i
//!                      -> guiding:   escort (or rigid) to p_s, the formation's controller
//!                      -> world.advance_commanded(u, targets, phase)
//! ```

pub mod cells;
pub mod config;
pub mod driver;
pub mod groups;
pub mod handover;
pub mod mpc;
pub mod satellite;
pub mod voronoi;

pub use config::{BaselineConfig, BaselineError, BaselineKind, GuidingMode};
pub use driver::BaselineDriver;

use herding::dynamics::Robot;
use herding::math::Vec2;
use herding::world::MissionContext;

/// What a baseline sees at step k: the true states (the paper's protocol).
#[derive(Clone, Copy, Debug)]
pub struct TrueState<'a> {
    /// k, the step.
    pub step: u32,
    /// Every defender, true state.
    pub defenders: &'a [Robot],
    /// Every attacker, true state.
    pub attackers: &'a [Robot],
}

/// One defending step of a baseline.
#[derive(Clone, Debug, PartialEq)]
pub struct BaselineDecision {
    /// u_i per defender, m/s² (the plant saturates them).
    pub commands: Vec<Vec2>,
    /// What each defender heads for or tracks (for the record's tracking error).
    pub targets: Vec<Vec2>,
}

/// A defending-phase controller of the comparison.
pub trait Baseline: Send {
    /// Starts a new mission.
    fn reset(&mut self, context: &MissionContext);
    /// The defending phase's commands at this step.
    fn defend(&mut self, state: &TrueState<'_>, context: &MissionContext) -> BaselineDecision;
    /// Its own capture or encirclement condition: the hand-over to guiding.
    fn captured(&self, state: &TrueState<'_>, context: &MissionContext) -> bool;
    /// While guiding, whether the swarm is still held (the driver re-opens to defending
    /// after the guiding configuration's `reopen_after_steps` steps without): by default,
    /// with groups, every attacker within [`groups::HOLD_REACH`] of its group
    /// ([`groups::Groups::hold`]), else the capture condition itself.
    fn holds(&self, state: &TrueState<'_>, context: &MissionContext) -> bool {
        match self.groups() {
            Some(groups) => groups.hold(state.defenders, state.attackers),
            None => self.captured(state, context),
        }
    }
    /// The groups, for a baseline that works with one group per attacker: the driver's
    /// [`handover::EscortGuiding`] needs them (without, it guides rigidly).
    fn groups(&self) -> Option<&groups::Groups> {
        None
    }
}

/// u = k_v (v_des − v): a desired velocity as an acceleration command (notes §1, the
/// harness: the authors' effective velocity-error gain `k_v2u`).
pub fn velocity_command(desired: Vec2, robot: &Robot, gain: herding::math::Real) -> Vec2 {
    (desired - robot.velocity) * gain
}

/// The context of a compare-c1 mission, for the baselines' tests.
#[cfg(test)]
pub(crate) fn test_context() -> MissionContext {
    let scenario = herding::Scenario::builtin("compare-c1").expect("builtin");
    let start = scenario.sample_start(&mut herding::world::mission_rng(1, herding::world::START_STREAM), None, None);
    MissionContext::of(&scenario, &start)
}
