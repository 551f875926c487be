//! The navigation system at p_p: distance-dependent measurement noise, a
//! constant-velocity Kalman filter per attacker, and the swarm descriptors
//! (SPEC.md §4). OWNER: helper H3.

use serde::{Deserialize, Serialize};

use crate::dynamics::Robot;
use crate::math::{Real, Vec2};

/// How noise grows with distance from p_p.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum NoiseProfile {
    /// 0 within r_env/3, rising linearly to the maximum at 2 r_env/3 (default).
    #[default]
    Paper,
    /// The prototype's heavier noise: 2.0 m and 0.4 m/s per metre beyond r_env/3, capped at r_env/3 m.
    Slope,
    /// No noise.
    Off,
}

/// Sensing settings (defaults from SPEC.md §4).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SensingConfig {
    pub profile: NoiseProfile,
    /// σ_p max, m (2.0).
    pub position_sigma_max: Real,
    /// σ_v max, m/s (0.4).
    pub velocity_sigma_max: Real,
    /// constant-velocity Kalman filter on (true).
    pub kalman: bool,
}

impl Default for SensingConfig {
    fn default() -> Self {
        Self { profile: NoiseProfile::Paper, position_sigma_max: 2.0, velocity_sigma_max: 0.4, kalman: true }
    }
}

/// (σ_p, σ_v) at distance `r` from p_p; `env_scale` is r_env (15 m).
pub fn noise_sigma(r: Real, cfg: &SensingConfig, env_scale: Real) -> (Real, Real) {
    let _ = (r, cfg, env_scale);
    todo!("H3")
}

/// The swarm as the defenders know it: per-attacker estimates and the descriptors.
#[derive(Clone, Debug, PartialEq, Default)]
pub struct SwarmEstimate {
    /// Estimated position and velocity per attacker.
    pub attackers: Vec<Robot>,
    /// c_att: mean estimated position, m.
    pub centre: Vec2,
    /// v_att: mean estimated velocity, m/s.
    pub velocity: Vec2,
    /// r_att: largest distance of an estimate from c_att (bias-corrected when the filter is off), m.
    pub radius: Real,
}

impl SwarmEstimate {
    /// The descriptors of exactly known attackers (no noise, no filter).
    pub fn exact(attackers: &[Robot]) -> Self {
        let _ = attackers;
        todo!("H3")
    }
}

/// The navigation system: measures every attacker each step and filters.
#[derive(Clone, Debug)]
pub struct Navigation {
    // H3: Kalman state per attacker.
}

impl Navigation {
    pub fn new(cfg: SensingConfig, env_scale: Real, protected_centre: Vec2, dt: Real, attackers: usize) -> Self {
        let _ = (cfg, env_scale, protected_centre, dt, attackers);
        todo!("H3")
    }

    /// Measures the true `attackers` with noise drawn from `rng`, updates the filters and returns
    /// the estimate. Every call draws the same number of random values (determinism).
    pub fn observe(&mut self, rng: &mut impl rand::Rng, attackers: &[Robot]) -> SwarmEstimate {
        let _ = (rng, attackers);
        todo!("H3")
    }
}
