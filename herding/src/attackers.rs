//! The attacking swarm's strategy (SPEC.md §3, paper Eq. 1 with the sign fixed and the
//! plateaued kernel of Eq. 2), and its hidden hyper-parameters (Table II). OWNER: helper H3.

use serde::{Deserialize, Serialize};

use crate::dynamics::Robot;
use crate::geometry::Disk;
use crate::math::{Real, Vec2};
use crate::strings::Strings;

/// The hidden hyper-parameters of one swarm (one set per episode; defenders never see them).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AttackerParams {
    pub k_ad: Real,
    pub k_ap: Real,
    pub k_aa: Real,
    pub r_aa_safe: Real,
    pub r_aa_avo: Real,
    pub r_ad_safe: Real,
    pub r_ad_avo: Real,
}

impl AttackerParams {
    /// The fixed set used for the first 2000 training episodes (SPEC.md §3).
    pub fn fixed() -> Self {
        Self { k_ad: 10.0, k_ap: 6.67, k_aa: 4.0, r_aa_safe: 1.0, r_aa_avo: 2.0, r_ad_safe: 0.9, r_ad_avo: 10.0 }
    }
}

/// Ranges of Table II, each [lo, hi]; r_aa_avo is drawn in [max(lo, r_aa_safe + 0.5), hi].
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct HiddenRanges {
    pub k_ad: [Real; 2],
    pub k_ap: [Real; 2],
    pub k_aa: [Real; 2],
    pub r_aa_safe: [Real; 2],
    pub r_aa_avo: [Real; 2],
    pub r_ad_safe: [Real; 2],
    pub r_ad_avo: [Real; 2],
}

impl Default for HiddenRanges {
    fn default() -> Self {
        Self {
            k_ad: [8.0, 12.0],
            k_ap: [5.0, 8.0],
            k_aa: [2.0, 4.0],
            r_aa_safe: [1.0, 2.0],
            r_aa_avo: [2.0, 5.0],
            r_ad_safe: [0.9, 1.8],
            r_ad_avo: [7.0, 14.0],
        }
    }
}

impl HiddenRanges {
    /// One draw of the hidden parameters.
    pub fn sample(&self, rng: &mut impl rand::Rng) -> AttackerParams {
        let _ = rng;
        todo!("H3")
    }
}

/// The plateaued kernel g(r; r1, r2) of SPEC.md §3.
pub fn kernel(r: Real, r1: Real, r2: Real) -> Real {
    let _ = (r, r1, r2);
    todo!("H3")
}

/// g'(r; r1, r2): the Eq. 2 branch's derivative at max(r, 1.01 r1) for r <= r2, else 0.
pub fn kernel_derivative(r: Real, r1: Real, r2: Real) -> Real {
    let _ = (r, r1, r2);
    todo!("H3")
}

/// What the attackers react to.
#[derive(Clone, Copy, Debug)]
pub struct AttackerInputs<'a> {
    pub attackers: &'a [Robot],
    /// True defender positions.
    pub defenders: &'a [Vec2],
    /// Effective strings between `defenders`.
    pub strings: &'a Strings,
    pub protected_centre: Vec2,
    pub obstacles: &'a [Disk],
    /// Attackers avoid obstacles (SPEC.md §3 choice; default true).
    pub avoid_obstacles: bool,
}

/// u_j for every attacker (paper Eq. 1, fixed): repulsion from the nearest formation point
/// (defenders and string segments), attraction to p_p, repulsion from the nearest other
/// attacker, repulsion from obstacles.
pub fn attacker_commands(inputs: &AttackerInputs<'_>, params: &AttackerParams) -> Vec<Vec2> {
    let _ = (inputs, params);
    todo!("H3")
}
