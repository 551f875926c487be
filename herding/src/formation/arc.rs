//! Analytic arc geometry (SPEC.md §5). OWNER: helper H1.

use crate::math::{Real, Vec2};
use super::Deployment;

/// R_arc, S_N, arc centre s and bottom b of a deployment.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ArcGeometry {
    /// R_arc = ζ'/(2 sin(δ/2)), m (very large, finite, as δ -> 0).
    pub radius: Real,
    /// S_N = sin(Nδ/2)/(N sin(δ/2)).
    pub shape_factor: Real,
    /// s = p_c + R_arc S_N e(φ).
    pub centre: Vec2,
    /// b = s − R_arc e(φ).
    pub bottom: Vec2,
}

impl ArcGeometry {
    /// The arc of deployment `d` for `n` defenders.
    pub fn of(d: &Deployment, n: usize) -> Self {
        let _ = (d, n);
        todo!("H1")
    }
}
