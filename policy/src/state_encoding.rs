//! The 12-value herding state (SPEC.md §8), in the formation frame (rotated by −φ),
//! normalised with fixed bounds that are stored with the checkpoint:
//!
//! ```text
//! [ζ, β, r_att_π, r_dp, cos φ_dp, sin φ_dp, r_ad, cos φ_ad, sin φ_ad, |v_rel|, cos φ_v, sin φ_v]
//! ```
//! (r_dp, φ_dp) is the vector p_c → p_p, (r_ad, φ_ad) the vector p_c → c_att and
//! v_rel = v_att − (mean defender velocity), all three rotated by −φ; the direction of
//! a vector shorter than 1e-9 is (1, 0). "Without velocity observation" fixes
//! (|v_rel|, cos φ_v, sin φ_v) = (v_a + v_d, 1, 0).

use herding::formation::{Formation, FormationBounds};
use herding::math::{Real, Vec2, rotate, unit};
use serde::{Deserialize, Serialize};

use crate::normalise::FeatureBounds;

/// Number of state features.
pub const STATE_FEATURES: usize = 12;

/// The features' names, in order (for logs and checkpoint metadata).
pub const FEATURE_NAMES: [&str; STATE_FEATURES] = [
    "zeta",
    "beta",
    "r_att_pi",
    "r_dp",
    "cos_phi_dp",
    "sin_phi_dp",
    "r_ad",
    "cos_phi_ad",
    "sin_phi_ad",
    "v_rel",
    "cos_phi_v",
    "sin_phi_v",
];

/// What one defender knows when it decides, at policy scale.
///
/// The World gives: the defender's own estimate θ_i (`formation`), the shared swarm
/// estimate (`swarm_centre`, `swarm_velocity`), the swarm radius already mapped to
/// policy scale (`swarm_radius` = r_att_π, `herding::formation::transfer::policy_swarm_radius`),
/// the protected centre p_p, and the mean velocity of the defenders (exact, shared).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StateInputs {
    /// θ_i = (p_c, φ, ζ, β) at policy scale.
    pub formation: Formation,
    /// c_att: estimated swarm centre, m.
    pub swarm_centre: Vec2,
    /// v_att: estimated mean attacker velocity, m/s.
    pub swarm_velocity: Vec2,
    /// r_att_π: swarm radius at policy scale, m.
    pub swarm_radius: Real,
    /// p_p: protected centre, m.
    pub protected_centre: Vec2,
    /// Mean defender velocity, m/s.
    pub defender_velocity: Vec2,
}

/// The fixed bounds of the 12 features (SPEC.md §8 table).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct StateBounds {
    /// Per feature, in the order of [`FEATURE_NAMES`].
    pub features: [FeatureBounds; STATE_FEATURES],
}

impl StateBounds {
    /// The SPEC bounds for a policy on `formation` bounds: ζ and β from them, r_att_π in
    /// [0, 5], distances in [0, `distance_cap`], |v_rel| in [0, `relative_speed_max`],
    /// trigonometric features in [−1, 1].
    pub fn new(formation: &FormationBounds, distance_cap: Real, relative_speed_max: Real) -> Self {
        let unit = FeatureBounds::new(-1.0, 1.0);
        let distance = FeatureBounds::new(0.0, distance_cap);
        Self {
            features: [
                FeatureBounds::new(formation.chord_min, formation.chord_max),
                FeatureBounds::new(formation.opening_min, formation.opening_max),
                FeatureBounds::new(0.0, 5.0),
                distance,
                unit,
                unit,
                distance,
                unit,
                unit,
                FeatureBounds::new(0.0, relative_speed_max),
                unit,
                unit,
            ],
        }
    }

    /// The SPEC bounds for a policy trained on `trained_team_size` defenders (N_π),
    /// distances capped at 20 m and v_a + v_d = 4.5 m/s.
    pub fn for_team(trained_team_size: usize) -> Self {
        Self::new(&FormationBounds::for_team(trained_team_size), 20.0, 4.5)
    }

    /// The upper bound of |v_rel| (v_a + v_d), used by the no-velocity variant.
    pub fn relative_speed_max(&self) -> Real {
        self.features[9].hi
    }

    /// Each raw feature mapped by `clip(2 (x − lo)/(hi − lo) − 1, −1, 1)`.
    pub fn normalise(&self, raw: &[Real; STATE_FEATURES]) -> [Real; STATE_FEATURES] {
        std::array::from_fn(|k| self.features[k].normalise(raw[k]))
    }

    /// The inverse map of [`normalise`](Self::normalise) (exact inside the bounds).
    pub fn denormalise(&self, normalised: &[Real; STATE_FEATURES]) -> [Real; STATE_FEATURES] {
        std::array::from_fn(|k| self.features[k].denormalise(normalised[k]))
    }
}

impl Default for StateBounds {
    fn default() -> Self {
        Self::for_team(8)
    }
}

/// Builds the state vector from [`StateInputs`].
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct StateEncoder {
    /// The normalisation bounds.
    pub bounds: StateBounds,
    /// Whether v_rel is observed (false: the fixed "without velocity observation" values).
    pub velocity_observation: bool,
}

impl Default for StateEncoder {
    fn default() -> Self {
        Self { bounds: StateBounds::default(), velocity_observation: true }
    }
}

/// (|v|, cos, sin) of `v` in the frame rotated by −`heading`.
fn polar_in_frame(v: Vec2, heading: Real) -> [Real; 3] {
    let local = rotate(v, -heading);
    let direction = unit(local);
    [local.norm(), direction.x, direction.y]
}

impl StateEncoder {
    /// The 12 raw features (m, rad, m/s; distances not yet capped).
    pub fn raw(&self, inputs: &StateInputs) -> [Real; STATE_FEATURES] {
        let theta = &inputs.formation;
        let to_protected = polar_in_frame(inputs.protected_centre - theta.centroid, theta.heading);
        let to_swarm = polar_in_frame(inputs.swarm_centre - theta.centroid, theta.heading);
        let relative = if self.velocity_observation {
            polar_in_frame(inputs.swarm_velocity - inputs.defender_velocity, theta.heading)
        } else {
            [self.bounds.relative_speed_max(), 1.0, 0.0]
        };
        [
            theta.chord,
            theta.opening,
            inputs.swarm_radius,
            to_protected[0],
            to_protected[1],
            to_protected[2],
            to_swarm[0],
            to_swarm[1],
            to_swarm[2],
            relative[0],
            relative[1],
            relative[2],
        ]
    }

    /// The normalised state in [−1, 1]^12.
    pub fn encode(&self, inputs: &StateInputs) -> [Real; STATE_FEATURES] {
        self.bounds.normalise(&self.raw(inputs))
    }

    /// The normalised state as the networks' `f32`.
    pub fn encode_f32(&self, inputs: &StateInputs) -> [f32; STATE_FEATURES] {
        self.encode(inputs).map(|x| x as f32)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use herding::math::vec2;
    use std::f64::consts::PI;

    fn inputs() -> StateInputs {
        StateInputs {
            formation: Formation { centroid: vec2(10.0, 0.0), heading: PI / 2.0, chord: 1.9, opening: PI },
            swarm_centre: vec2(10.0, 8.0),
            swarm_velocity: vec2(0.0, -2.0),
            swarm_radius: 2.5,
            protected_centre: vec2(0.0, 0.0),
            defender_velocity: vec2(1.0, 0.0),
        }
    }

    fn close(a: Real, b: Real) -> bool {
        (a - b).abs() < 1e-12
    }

    #[test]
    fn raw_features_are_in_the_formation_frame() {
        let raw = StateEncoder::default().raw(&inputs());
        assert_eq!(&raw[..3], &[1.9, PI, 2.5]);
        // p_c → p_p = (−10, 0) in the world; rotated by −π/2 it is (0, 10): straight left.
        assert!(close(raw[3], 10.0) && close(raw[4], 0.0) && close(raw[5], 1.0));
        // p_c → c = (0, 8): along φ, straight ahead.
        assert!(close(raw[6], 8.0) && close(raw[7], 1.0) && close(raw[8], 0.0));
        // v_rel = (−1, −2) in the world; rotated by −π/2: (−2, 1).
        let s5 = 5.0f64.sqrt();
        assert!(close(raw[9], s5) && close(raw[10], -2.0 / s5) && close(raw[11], 1.0 / s5));
    }

    #[test]
    fn normalised_values_follow_the_spec_bounds() {
        let s = StateEncoder::default().encode(&inputs());
        assert!(close(s[0], 0.0), "ζ = 1.9 is the middle of [0.8, 3.0]");
        let beta_hi = 2.0 * PI * 7.5 / 8.0;
        assert!(close(s[1], 2.0 * (PI - PI / 4.0) / (beta_hi - PI / 4.0) - 1.0));
        assert!(close(s[2], 0.0) && close(s[3], 0.0) && close(s[6], -0.2));
        assert!(close(s[9], 2.0 * 5.0f64.sqrt() / 4.5 - 1.0));
        let mut far = inputs();
        far.swarm_centre = vec2(10.0, 80.0);
        assert_eq!(StateEncoder::default().encode(&far)[6], 1.0, "distances capped at 20 m");
    }

    #[test]
    fn without_velocity_observation_fixes_the_velocity_features() {
        let encoder = StateEncoder { velocity_observation: false, ..StateEncoder::default() };
        let raw = encoder.raw(&inputs());
        assert_eq!(&raw[9..], &[4.5, 1.0, 0.0]);
        assert_eq!(&encoder.encode(&inputs())[9..], &[1.0, 1.0, 0.0]);
        assert_eq!(&raw[..9], &StateEncoder::default().raw(&inputs())[..9]);
    }

    #[test]
    fn zero_vectors_point_along_the_frame_x_axis() {
        let mut i = inputs();
        i.swarm_centre = i.formation.centroid;
        i.swarm_velocity = i.defender_velocity;
        let raw = StateEncoder::default().raw(&i);
        assert_eq!(&raw[6..9], &[0.0, 1.0, 0.0]);
        assert_eq!(&raw[9..], &[0.0, 1.0, 0.0]);
    }

    #[test]
    fn normalisation_round_trips_inside_the_bounds() {
        let bounds = StateBounds::default();
        let raw = StateEncoder::default().raw(&inputs());
        let back = bounds.denormalise(&bounds.normalise(&raw));
        for (a, b) in raw.iter().zip(&back) {
            assert!((a - b).abs() < 1e-12);
        }
    }
}
