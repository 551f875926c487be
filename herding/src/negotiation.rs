//! The negotiation step (SPEC.md §9, paper Eq. 4) with Metropolis weights. OWNER: helper H2.
//!
//! ```text
//! θ_i(k+1) = clip(θ_i(k) + dt π(s_i(k)) + Σ_{j∈N_i(k)} w_ij (θ_j(k) ⊖ θ_i(k)))
//! w_ij     = min(c_θ dt, 1/(1 + max(d_i, d_j)))
//! ```

use serde::{Deserialize, Serialize};

use crate::formation::{Formation, FormationBounds, FormationRate};
use crate::math::{Real, Vec2};

/// Consensus settings.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct NegotiationConfig {
    /// c_θ (default 1.0); 0 switches negotiation off.
    pub gain: Real,
}

impl Default for NegotiationConfig {
    fn default() -> Self {
        Self { gain: 1.0 }
    }
}

/// One estimate message: θ_j(k) and its sender's neighbour count d_j.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EstimateMessage {
    pub sender: usize,
    pub theta: Formation,
    pub neighbour_count: usize,
}

/// The defenders within `comm_radius` of defender `i` (excluding i), by actual positions.
pub fn neighbours_within(i: usize, positions: &[Vec2], comm_radius: Real) -> Vec<usize> {
    let _ = (i, positions, comm_radius);
    todo!("H2")
}

/// θ_i(k+1) for one defender from its own θ_i(k), its own rate π(s_i(k)), and the
/// messages that arrived from its neighbours this step (`own_neighbour_count` is d_i).
/// The p_c part of the rate is rotated by θ_i's own φ; the φ difference is wrapped.
pub fn negotiate(
    own: &Formation,
    own_rate: &FormationRate,
    own_neighbour_count: usize,
    received: &[EstimateMessage],
    dt: Real,
    cfg: &NegotiationConfig,
    bounds: &FormationBounds,
    protected_centre: Vec2,
) -> Formation {
    let _ = (own, own_rate, own_neighbour_count, received, dt, cfg, bounds, protected_centre);
    todo!("H2")
}
