//! Per-step metrics (SPEC.md §6): D_P, D_S, consensus error, minimum inter-defender
//! distance, formation tracking error. OWNER: helper H1.

use crate::formation::Formation;
use crate::geometry::Disk;
use crate::math::{Real, Vec2};

/// D_P = min_j max(|p_j − p_p| − ρ_p, 0).
pub fn distance_to_protected(attackers: &[Vec2], protected: &Disk) -> Real {
    let _ = (attackers, protected);
    todo!("H1")
}

/// D_S = max(|c_att − p_s| − ρ_s, 0) with c_att the true swarm centre.
pub fn distance_to_safe(swarm_centre: Vec2, safe: &Disk) -> Real {
    let _ = (swarm_centre, safe);
    todo!("H1")
}

/// D_σ per parameter (x, y, φ, ζ, β): the mean over defenders of |θ_i − mean θ| (angles wrapped
/// about their circular mean).
pub fn consensus_error(estimates: &[Formation]) -> [Real; 5] {
    let _ = estimates;
    todo!("H1")
}

/// The mean θ (circular mean for φ).
pub fn mean_formation(estimates: &[Formation]) -> Formation {
    let _ = estimates;
    todo!("H1")
}

/// Minimum distance between any two defenders, m (+∞ for fewer than two).
pub fn min_pairwise_distance(positions: &[Vec2]) -> Real {
    let _ = positions;
    todo!("H1")
}

/// Mean |p_i − p_i*|, m.
pub fn tracking_error(positions: &[Vec2], slots: &[Vec2]) -> Real {
    let _ = (positions, slots);
    todo!("H1")
}
