//! The plant model a scenario chooses (SPEC.md §2, §10): the double integrator of
//! [`dynamics`](crate::dynamics), or TurtleBot3-like unicycles that turn the same command
//! into a forward speed and a turning rate.
//!
//! ```text
//! double integrator:  u -> v' = clip(v + u dt) -> p += (v + v') dt / 2
//! unicycle:           v = clip(e(θ)·u, ±v_max), ω = clip(e(θ + π/2)·u, ±ω_max)
//!                     p += v e(θ) dt,  θ += ω dt
//! ```
//!
//! A unicycle has a heading the double integrator lacks: [`Headings`] holds it beside the
//! robots, owned by whoever moves them (the in-process World, the constellation's plant).

use serde::{Deserialize, Serialize};

use crate::dynamics::{Limits, Robot, integrate_all};
use crate::math::{Real, Vec2, bearing, heading_vector, wrap_angle};

/// Speed and turning-rate bounds of one kind of unicycle robot.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct UnicycleLimits {
    /// Largest forward speed |v|, m/s (v may be negative: the robot backs up).
    pub v_max: Real,
    /// Largest turning rate |ω|, rad/s.
    pub omega_max: Real,
}

/// How the robots move.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub enum PlantModel {
    /// Both sides are double integrators (SPEC.md §2), bounded by the scenario's `Limits`.
    #[default]
    DoubleIntegrator,
    /// Both sides are unicycles (SPEC.md §10), in the world's (simulation) units.
    Unicycle {
        /// The defenders' bounds.
        defenders: UnicycleLimits,
        /// The attackers' bounds.
        attackers: UnicycleLimits,
    },
}

impl PlantModel {
    /// The name in files and summaries: "double-integrator" or "unicycle".
    pub fn name(&self) -> &'static str {
        match self {
            PlantModel::DoubleIntegrator => "double-integrator",
            PlantModel::Unicycle { .. } => "unicycle",
        }
    }
}

/// Every robot's heading θ (rad), defenders then attackers; empty for the double
/// integrator, which has none.
#[derive(Clone, Debug, PartialEq, Default)]
pub struct Headings {
    /// θ per defender.
    pub defenders: Vec<Real>,
    /// θ per attacker.
    pub attackers: Vec<Real>,
}

impl Headings {
    /// The headings at a start **(choice: SPEC.md §10 leaves them open)**: each of the
    /// `defender_count` defenders faces the formation's heading φ (toward the swarm), each
    /// attacker faces the protected area it heads for. Empty for the double integrator.
    pub fn at_start(
        plant: &PlantModel,
        defender_count: usize,
        formation_heading: Real,
        attackers: &[Robot],
        protected_centre: Vec2,
    ) -> Self {
        match plant {
            PlantModel::DoubleIntegrator => Self::default(),
            PlantModel::Unicycle { .. } => Self {
                defenders: vec![wrap_angle(formation_heading); defender_count],
                attackers: attackers.iter().map(|a| bearing(protected_centre - a.position)).collect(),
            },
        }
    }
}

/// One unicycle step of SPEC.md §10 for one robot: the command u (what the control law or
/// the attackers' rule gives) becomes the forward speed v = e(θ)·u clipped to ±v_max and
/// the turning rate ω = e(θ + π/2)·u clipped to ±ω_max; then p += v e(θ) dt and
/// θ += ω dt. The robot's velocity becomes v e(θ) with the θ it moved along.
#[inline]
pub fn unicycle_step(limits: &UnicycleLimits, dt: Real, robot: &mut Robot, heading: &mut Real, command: Vec2) {
    let forward = heading_vector(*heading);
    let left = heading_vector(*heading + std::f64::consts::FRAC_PI_2);
    let speed = forward.dot(&command).clamp(-limits.v_max, limits.v_max);
    let turn = left.dot(&command).clamp(-limits.omega_max, limits.omega_max);
    robot.velocity = forward * speed;
    robot.position += robot.velocity * dt;
    *heading = wrap_angle(*heading + turn * dt);
}

/// Moves one side of the world one step: the double integrator bounded by `limits`, or
/// the unicycle bounded by `unicycle` with `headings` (one per robot).
pub fn move_robots(
    plant: Option<&UnicycleLimits>,
    limits: &Limits,
    dt: Real,
    robots: &mut [Robot],
    headings: &mut [Real],
    commands: &[Vec2],
) {
    match plant {
        None => integrate_all(limits, dt, robots, commands),
        Some(unicycle) => {
            debug_assert_eq!(robots.len(), headings.len(), "one heading per unicycle");
            for ((robot, heading), &u) in robots.iter_mut().zip(headings.iter_mut()).zip(commands) {
                unicycle_step(unicycle, dt, robot, heading, u);
            }
        }
    }
}

impl PlantModel {
    /// The defenders' unicycle bounds (None for the double integrator).
    pub fn defender_unicycle(&self) -> Option<&UnicycleLimits> {
        match self {
            PlantModel::DoubleIntegrator => None,
            PlantModel::Unicycle { defenders, .. } => Some(defenders),
        }
    }

    /// The attackers' unicycle bounds (None for the double integrator).
    pub fn attacker_unicycle(&self) -> Option<&UnicycleLimits> {
        match self {
            PlantModel::DoubleIntegrator => None,
            PlantModel::Unicycle { attackers, .. } => Some(attackers),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::vec2;

    const TURTLE: UnicycleLimits = UnicycleLimits { v_max: 0.15, omega_max: 0.8 };

    #[test]
    fn a_unicycle_drives_along_its_heading_and_turns_toward_the_command() {
        let mut robot = Robot::at_rest(vec2(0.0, 0.0));
        let mut heading = 0.0;
        // Straight ahead, 1 m/s asked: clipped to 0.15, no turn.
        unicycle_step(&TURTLE, 0.1, &mut robot, &mut heading, vec2(1.0, 0.0));
        assert!((robot.position - vec2(0.015, 0.0)).norm() < 1e-12);
        assert!((robot.velocity - vec2(0.15, 0.0)).norm() < 1e-12);
        assert_eq!(heading, 0.0);
        // To the left: no forward speed, ω clipped to 0.8 rad/s.
        unicycle_step(&TURTLE, 0.1, &mut robot, &mut heading, vec2(0.0, 5.0));
        assert!((robot.position - vec2(0.015, 0.0)).norm() < 1e-12, "a sideways command does not translate");
        assert!((heading - 0.08).abs() < 1e-12);
        // Behind: it backs up (v may be negative).
        let mut back = Robot::at_rest(vec2(0.0, 0.0));
        let mut h = 0.0;
        unicycle_step(&TURTLE, 0.1, &mut back, &mut h, vec2(-0.1, 0.0));
        assert!((back.position.x + 0.01).abs() < 1e-12);
    }

    #[test]
    fn a_unicycle_chasing_a_point_ends_there() {
        // u = 2 (target - p): the control law's position term; the robot turns and drives.
        let target = vec2(1.0, 1.0);
        let mut robot = Robot::at_rest(vec2(0.0, 0.0));
        let mut heading = std::f64::consts::PI;
        for _ in 0..400 {
            let u = (target - robot.position) * 2.0;
            unicycle_step(&TURTLE, 1.0 / 15.0, &mut robot, &mut heading, u);
        }
        assert!((robot.position - target).norm() < 0.02, "{}", robot.position);
    }

    #[test]
    fn the_double_integrator_has_no_headings() {
        let h = Headings::at_start(&PlantModel::DoubleIntegrator, 3, 1.0, &[Robot::default()], Vec2::zeros());
        assert!(h.defenders.is_empty() && h.attackers.is_empty());
        let unicycle = PlantModel::Unicycle { defenders: TURTLE, attackers: TURTLE };
        let h = Headings::at_start(&unicycle, 3, 1.0, &[Robot::at_rest(vec2(0.0, 5.0))], Vec2::zeros());
        assert_eq!(h.defenders, vec![1.0; 3]);
        assert!((h.attackers[0] + std::f64::consts::FRAC_PI_2).abs() < 1e-12, "faces p_p below it");
    }
}
