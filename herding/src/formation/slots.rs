//! Slot positions (SPEC.md §5, paper Appendix A). OWNER: helper H1 — replace the todo!() bodies.

use crate::math::{Real, Vec2};
use super::Deployment;

/// p_i* for i = 1..N (0-based here) of the deployment `d` for `n` defenders;
/// `slot_spacing` is r_d1 (two layers when ζ' < r_d1).
pub fn slots(d: &Deployment, n: usize, slot_spacing: Real) -> Vec<Vec2> {
    let _ = (d, n, slot_spacing);
    todo!("H1")
}

/// The two-layer offset D_r = sqrt(r_d1² − ζ'²)/(2 cos(δ/2)), 0 when ζ' >= r_d1.
pub fn layer_offset(chord: Real, opening: Real, n: usize, slot_spacing: Real) -> Real {
    let _ = (chord, opening, n, slot_spacing);
    todo!("H1")
}
