//! The formation: its five decision parameters θ = (p_c, φ, ζ, β), the rates the
//! policy decides, their bounds, and the deployment geometry (SPEC.md §5).
//!
//! - [`Formation`]: θ at policy scale (what states, actions and estimates hold);
//! - [`FormationRate`]: the action a = dθ/dt, with `d p_c/dt = R(φ)(vx, vy)`;
//! - [`bounds`]: the policy box and the action box, clipping and Euler integration;
//! - [`slots`]: the two-layer slot map of Appendix A;
//! - [`arc`]: the analytic arc (radius, centre, bottom);
//! - [`transfer`]: scale-adaptive transfer and barrier correction (SPEC.md §9),
//!   which turn θ into the deployment values ζ', β' used by the slots.

pub mod arc;
pub mod bounds;
pub mod slots;
pub mod transfer;

use serde::{Deserialize, Serialize};

use crate::math::{Real, Vec2, vec2};

pub use arc::ArcGeometry;
pub use bounds::{ActionBounds, FormationBounds};
pub use transfer::{Deployment, TransferConfig, TransferMode};

/// θ = (p_c, φ, ζ, β) at policy scale (SPEC.md §5).
#[derive(Clone, Copy, Debug, PartialEq, Default, Serialize, Deserialize)]
pub struct Formation {
    /// p_c: centroid of the slots, m.
    pub centroid: Vec2,
    /// φ: the direction the opening faces (the attackers are on the +φ side), rad, wrapped.
    pub heading: Real,
    /// ζ: chord between consecutive slots, m, in [0.8, 3.0] at policy scale.
    pub chord: Real,
    /// β: central angle of the chain, rad, in [π/4, 2π(N_π − 0.5)/N_π].
    pub opening: Real,
}

impl Formation {
    /// θ as the five numbers (x, y, φ, ζ, β).
    pub fn to_array(&self) -> [Real; 5] {
        [self.centroid.x, self.centroid.y, self.heading, self.chord, self.opening]
    }

    /// θ from the five numbers (x, y, φ, ζ, β).
    pub fn from_array(a: [Real; 5]) -> Self {
        Self { centroid: vec2(a[0], a[1]), heading: a[2], chord: a[3], opening: a[4] }
    }

    /// Whether `other` is the same θ to the last bit (−0 and +0 differ, a NaN equals
    /// itself): what a pure function of θ may be computed once for.
    pub fn same_bits(&self, other: &Formation) -> bool {
        self.to_array().iter().zip(other.to_array()).all(|(a, b)| a.to_bits() == b.to_bits())
    }
}

/// The distinct estimates among `estimates` (to the last bit, [`Formation::same_bits`]),
/// in order of first appearance, and each estimate's index among them. A team that
/// negotiates without faults from equal start estimates holds one θ for every defender
/// (the consensus differences are exactly zero), so what is a pure function of θ is
/// computed once for the team.
pub fn distinct_estimates(estimates: &[Formation]) -> (Vec<Formation>, Vec<usize>) {
    let mut distinct: Vec<Formation> = Vec::new();
    let index = estimates
        .iter()
        .map(|theta| match distinct.iter().position(|d| d.same_bits(theta)) {
            Some(k) => k,
            None => {
                distinct.push(*theta);
                distinct.len() - 1
            }
        })
        .collect();
    (distinct, index)
}

/// The action a = dθ/dt (SPEC.md §5). The centroid velocity is given in the
/// formation frame (x toward the opening): `d p_c/dt = R(φ)(vx, vy)`.
#[derive(Clone, Copy, Debug, PartialEq, Default, Serialize, Deserialize)]
pub struct FormationRate {
    /// (vx, vy) in the formation frame, m/s; |(vx, vy)| <= 1.5.
    pub centroid_velocity: Vec2,
    /// φ̇, rad/s; |φ̇| <= 0.25.
    pub heading_rate: Real,
    /// ζ̇, m/s; |ζ̇| <= 0.4.
    pub chord_rate: Real,
    /// β̇, rad/s; |β̇| <= 2/3.
    pub opening_rate: Real,
}

impl FormationRate {
    /// The action as five numbers (vx, vy, φ̇, ζ̇, β̇).
    pub fn to_array(&self) -> [Real; 5] {
        [self.centroid_velocity.x, self.centroid_velocity.y, self.heading_rate, self.chord_rate, self.opening_rate]
    }

    /// The action from five numbers (vx, vy, φ̇, ζ̇, β̇).
    pub fn from_array(a: [Real; 5]) -> Self {
        Self { centroid_velocity: vec2(a[0], a[1]), heading_rate: a[2], chord_rate: a[3], opening_rate: a[4] }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn distinct_estimates_tell_apart_every_bit() {
        let a = Formation { centroid: vec2(1.0, 2.0), heading: 0.0, chord: 1.5, opening: 2.0 };
        let b = Formation { heading: -0.0, ..a };
        let c = Formation { chord: 1.5 + 1e-15, ..a };
        let (distinct, index) = distinct_estimates(&[a, a, b, c, a, b]);
        assert_eq!(distinct.len(), 3, "-0 and +0, and one ulp, are other estimates");
        assert_eq!(index, vec![0, 0, 1, 2, 0, 1]);
        assert!(distinct[1].same_bits(&b) && !a.same_bits(&b) && a.same_bits(&a));
        assert_eq!(distinct_estimates(&[]), (Vec::new(), Vec::new()));
    }
}
