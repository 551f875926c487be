//! The guiding phase: a velocity obstacle steers the closed loop toward the safe area
//! (SPEC.md §9). OWNER: helper H2.

use serde::{Deserialize, Serialize};

use crate::geometry::Disk;
use crate::math::{Real, Vec2};

/// Guiding settings (defaults from SPEC.md §9).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct GuidingConfig {
    /// v_g = speed_factor · min(v_a, v_d) (0.75).
    pub speed_factor: Real,
    /// look-ahead of the truncated cones, s (5).
    pub lookahead: Real,
    /// added to the loop radius, m (0.5).
    pub loop_margin: Real,
    /// steps with the estimated loop open before the team returns to defending (5).
    pub reopen_after_steps: u32,
}

impl Default for GuidingConfig {
    fn default() -> Self {
        Self { speed_factor: 0.75, lookahead: 5.0, loop_margin: 0.5, reopen_after_steps: 5 }
    }
}

/// R_loop = ζ'/(2 sin(π/N)) + D_r + margin.
pub fn loop_radius(chord: Real, layer_offset: Real, n: usize, margin: Real) -> Real {
    let _ = (chord, layer_offset, n, margin);
    todo!("H2")
}

/// The loop's velocity: v_ref = v_g unit(p_s − c_att) min(1, |p_s − c_att|/ρ_s), then the
/// velocity obstacle against `obstacles` and the protected area (radius ρ_p + R_loop).
/// `loop_centre` is the loop's current centre (the swarm estimate's centre is `swarm_centre`).
pub fn guiding_velocity(
    loop_centre: Vec2,
    loop_radius: Real,
    swarm_centre: Vec2,
    safe: &Disk,
    protected: &Disk,
    obstacles: &[Disk],
    guiding_speed: Real,
    cfg: &GuidingConfig,
) -> Vec2 {
    let _ = (loop_centre, loop_radius, swarm_centre, safe, protected, obstacles, guiding_speed, cfg);
    todo!("H2")
}
