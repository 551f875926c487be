//! Every model constant of SPEC.md §1 and §12, with its default, in one place.
//! A scenario's `[model]` table overrides any of them (unknown keys are rejected).

use serde::{Deserialize, Serialize};

use crate::control::ControlGains;
use crate::formation::{ActionBounds, FormationBounds, TransferConfig};
use crate::guiding::GuidingConfig;
use crate::math::Real;
use crate::negotiation::NegotiationConfig;
use crate::sensing::SensingConfig;

/// The model parameters of one scenario (SPEC.md §1, defaults there).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ModelParams {
    /// dt, s (0.1).
    pub dt: Real,
    /// T_def: defending-phase limit, steps (2000).
    pub defending_limit: u32,
    /// T_max: whole-mission limit, steps (4000).
    pub mission_limit: u32,
    /// r_env: scale constant of the noise thresholds and r_ap, m (15).
    pub env_scale: Real,
    /// r_str: nominal barrier threshold, m (3.0).
    pub barrier_threshold: Real,
    /// string tolerance: strings exist up to tolerance·λ_str·r_str (1.05).
    pub string_tolerance: Real,
    /// λ_str: effective barrier coefficient (1.0, Table IV).
    pub barrier_coefficient: Real,
    /// r_com: communication radius, m (5.0).
    pub comm_radius: Real,
    /// r_d1: two-layer slot spacing, m (1.0).
    pub slot_spacing: Real,
    /// N_π: the team size the policy is trained on (8).
    pub trained_team_size: usize,
    /// r_att_ref: reference swarm radius of the transfer, m (3.5).
    pub reference_swarm_radius: Real,
    /// Bounds of θ at policy scale (SPEC.md §5), for a policy trained on N_π = 8 defenders.
    pub formation_bounds: FormationBounds,
    /// Bounds of the action a = dθ/dt (SPEC.md §5).
    pub action_bounds: ActionBounds,
    /// Scale-adaptive transfer of θ to the deployed team and barrier correction (SPEC.md §9).
    pub transfer: TransferConfig,
    /// Measurement noise and Kalman filter of the navigation system (SPEC.md §4).
    pub sensing: SensingConfig,
    /// Gains and thresholds of the defenders' control law (SPEC.md §9).
    pub control: ControlGains,
    /// Consensus on θ among neighbours: the gain c_θ (1.0; 0 switches negotiation off).
    pub negotiation: NegotiationConfig,
    /// Guiding-phase settings: guiding speed, look-ahead, loop margin, reopen steps (SPEC.md §9).
    pub guiding: GuidingConfig,
    /// Attackers are repelled by obstacles (SPEC.md §3 choice; true).
    pub attackers_avoid_obstacles: bool,
}

impl Default for ModelParams {
    fn default() -> Self {
        Self {
            dt: 0.1,
            defending_limit: 2000,
            mission_limit: 4000,
            env_scale: 15.0,
            barrier_threshold: 3.0,
            string_tolerance: 1.05,
            barrier_coefficient: 1.0,
            comm_radius: 5.0,
            slot_spacing: 1.0,
            trained_team_size: 8,
            reference_swarm_radius: 3.5,
            formation_bounds: FormationBounds::for_team(8),
            action_bounds: ActionBounds::default(),
            transfer: TransferConfig::default(),
            sensing: SensingConfig::default(),
            control: ControlGains::default(),
            negotiation: NegotiationConfig::default(),
            guiding: GuidingConfig::default(),
            attackers_avoid_obstacles: true,
        }
    }
}

impl ModelParams {
    /// The effective barrier threshold 1.05 λ_str r_str, m: strings seen by attackers,
    /// the closed-loop and surrounded tests, the phase switch.
    pub fn effective_barrier(&self) -> Real {
        self.string_tolerance * self.barrier_coefficient * self.barrier_threshold
    }

    /// The transfer context for a team of `team_size`.
    pub fn transfer_context(&self, team_size: usize) -> crate::formation::transfer::TransferContext {
        crate::formation::transfer::TransferContext {
            team_size,
            trained_team_size: self.trained_team_size,
            reference_swarm_radius: self.reference_swarm_radius,
            barrier_coefficient: self.barrier_coefficient,
            barrier_threshold: self.barrier_threshold,
            slot_spacing: self.slot_spacing,
        }
    }
}
