//! The non-escape angle φ_nea (SPEC.md §6): how much of the swarm's escape
//! directions the formation blocks, with its validity cases. OWNER: helper H1.

use crate::formation::Deployment;
use crate::math::{Real, Vec2};

/// Inputs of φ_nea.
#[derive(Clone, Copy, Debug)]
pub struct NonEscapeInputs<'a> {
    /// c: swarm centre, m.
    pub swarm_centre: Vec2,
    /// r_att: swarm radius, m.
    pub swarm_radius: Real,
    /// Actual defender positions in index order.
    pub defenders: &'a [Vec2],
    /// The deployed formation (p_c, φ, ζ', β') whose analytic arc is used.
    pub deployment: &'a Deployment,
    /// Nominal barrier threshold r_str, m (disks of radius 1.05 r_str/2).
    pub barrier_threshold: Real,
}

/// φ_nea in [0, 2π]: 0 when invalid, 2π when >= 1.99π.
pub fn non_escape_angle(inputs: &NonEscapeInputs<'_>) -> Real {
    let _ = inputs;
    todo!("H1")
}
