//! Double-integrator dynamics shared by defenders and attackers (SPEC.md §2).
//!
//! ```text
//! u  <- u clipped in norm to u_max
//! v' = (v + u dt) clipped in norm to v_max
//! p  <- p + (v + v') dt / 2;   v <- v'
//! ```

use serde::{Deserialize, Serialize};

use crate::math::{Real, Vec2, clip_norm};

/// Speed and acceleration bounds of one kind of robot.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Limits {
    /// Maximum speed, m/s (defenders 2.0, superior attackers 2.5, inferior 1.5).
    pub v_max: Real,
    /// Maximum acceleration command, m/s² (defenders 15, superior attackers 20, inferior 10).
    pub u_max: Real,
}

/// Position and velocity of one robot, true state.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct Robot {
    /// m
    pub position: Vec2,
    /// m/s
    pub velocity: Vec2,
}

impl Robot {
    /// A robot at rest at `position`.
    pub fn at_rest(position: Vec2) -> Self {
        Self { position, velocity: Vec2::zeros() }
    }
}

/// One step of the double integrator of SPEC.md §2 for one robot.
#[inline]
pub fn integrate(limits: &Limits, dt: Real, robot: &mut Robot, command: Vec2) {
    let u = clip_norm(command, limits.u_max);
    let v_next = clip_norm(robot.velocity + u * dt, limits.v_max);
    robot.position += (robot.velocity + v_next) * (dt / 2.0);
    robot.velocity = v_next;
}

/// [`integrate`] for a whole team; `commands[i]` drives `robots[i]`.
pub fn integrate_all(limits: &Limits, dt: Real, robots: &mut [Robot], commands: &[Vec2]) {
    debug_assert_eq!(robots.len(), commands.len());
    for (robot, &u) in robots.iter_mut().zip(commands) {
        integrate(limits, dt, robot, u);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::vec2;

    #[test]
    fn trapezoidal_update_with_clipping() {
        let limits = Limits { v_max: 2.0, u_max: 15.0 };
        let mut r = Robot::at_rest(vec2(0.0, 0.0));
        // 100 m/s² is clipped to 15: v' = 1.5, p = 0.075.
        integrate(&limits, 0.1, &mut r, vec2(100.0, 0.0));
        assert!((r.velocity.x - 1.5).abs() < 1e-12);
        assert!((r.position.x - 0.075).abs() < 1e-12);
        // v' = 3.0 clipped to 2.0; p += (1.5 + 2.0) * 0.05.
        integrate(&limits, 0.1, &mut r, vec2(15.0, 0.0));
        assert!((r.velocity.x - 2.0).abs() < 1e-12);
        assert!((r.position.x - 0.25).abs() < 1e-12);
    }
}
