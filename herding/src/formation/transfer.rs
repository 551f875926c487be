//! Scale-adaptive transfer and barrier correction (SPEC.md §9, Appendices D, E). OWNER: helper H1.
//! Turns θ at policy scale into the deployment values ζ', β' the slots use.

use serde::{Deserialize, Serialize};

use crate::math::{Real, Vec2};
use super::Formation;

/// θ as deployed: the same centroid and heading, deployment chord ζ' and opening β'.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct Deployment {
    /// p_c, m.
    pub centroid: Vec2,
    /// φ, rad.
    pub heading: Real,
    /// ζ', m.
    pub chord: Real,
    /// β', rad.
    pub opening: Real,
}

/// `paper` (SPEC.md §9 as the paper) or `consistent` (the ring-to-swarm ratio is physical).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum TransferMode {
    #[default]
    Paper,
    Consistent,
}

/// Everything the transfer needs besides θ and the swarm radius.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TransferConfig {
    /// paper | consistent (default paper).
    pub mode: TransferMode,
    /// Barrier correction on (default true); off means C(z) = min(z, r_str).
    pub barrier_correction: bool,
    /// f applied when N > 2 N_π (default 1.1).
    pub large_scale_factor: Real,
}

impl Default for TransferConfig {
    fn default() -> Self {
        Self { mode: TransferMode::Paper, barrier_correction: true, large_scale_factor: 1.1 }
    }
}

/// Inputs of the transfer that come from the model parameters.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TransferContext {
    /// N, the deployed team size.
    pub team_size: usize,
    /// N_π, the team size the policy was trained on (8).
    pub trained_team_size: usize,
    /// r_att_ref, m (3.5).
    pub reference_swarm_radius: Real,
    /// λ_str (1.0).
    pub barrier_coefficient: Real,
    /// r_str nominal, m (3.0).
    pub barrier_threshold: Real,
    /// r_d1, m (1.0); ζ' >= r_d1/2.
    pub slot_spacing: Real,
}

/// The deployment of θ (SPEC.md §9): β' = clip(κ_β β, π/4, 2π(N−0.5)/N), ζ' = max(r_d1/2, C(z)).
/// At N = N_π there is no transfer: ζ' = ζ, β' = β. `swarm_radius` is r_att from the estimates.
pub fn deploy(theta: &Formation, swarm_radius: Real, ctx: &TransferContext, cfg: &TransferConfig) -> Deployment {
    let _ = (theta, swarm_radius, ctx, cfg);
    todo!("H1")
}

/// r_att_π: the swarm radius as the policy sees it ((N_π/N) r_att in `paper`, r_att/κ in `consistent`;
/// r_att itself at N = N_π).
pub fn policy_swarm_radius(swarm_radius: Real, ctx: &TransferContext, cfg: &TransferConfig) -> Real {
    let _ = (swarm_radius, ctx, cfg);
    todo!("H1")
}
