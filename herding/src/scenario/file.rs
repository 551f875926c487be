//! `ScenarioFile`: the TOML layout, field for field, with `deny_unknown_fields` on every
//! table and the SPEC.md defaults for every optional key. Nothing here is checked; that is
//! `validate`'s job. Angles are in degrees (or units of π for β) as a person writes them.

use serde::Deserialize;

use super::{HiddenSource, InitKind};
use crate::attackers::{AttackerParams, HiddenRanges};
use crate::math::Real;
use crate::params::ModelParams;
use crate::plant::UnicycleLimits;

/// The whole file.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct ScenarioFile {
    pub name: String,
    #[serde(default)]
    pub description: String,
    pub defenders: TeamFile,
    pub attackers: AttackersFile,
    #[serde(default)]
    pub protected: ProtectedFile,
    #[serde(default)]
    pub safe: SafeFile,
    #[serde(default)]
    pub start: StartFile,
    #[serde(default)]
    pub obstacles: Vec<ObstacleFile>,
    #[serde(default)]
    pub model: ModelParams,
    #[serde(default)]
    pub plant: Option<PlantFile>,
    #[serde(default)]
    pub lab: Option<LabFile>,
}

/// `[plant]`: how the robots move (default: the double integrator).
#[derive(Clone, Copy, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct PlantFile {
    pub kind: PlantKindFile,
    /// The unicycle bounds, in lab units when `[lab]` is given.
    pub defenders: Option<UnicycleLimits>,
    pub attackers: Option<UnicycleLimits>,
}

/// `[plant] kind`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub(super) enum PlantKindFile {
    DoubleIntegrator,
    Unicycle,
}

/// `[lab]`: the lab's units (SPEC.md §10).
#[derive(Clone, Copy, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct LabFile {
    /// s_L, lab metres per simulation metre.
    pub length_scale: Real,
    /// The lab's control period, s (1/15).
    pub dt: Real,
}

/// `[defenders]`.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct TeamFile {
    pub count: usize,
    pub v_max: Real,
    pub u_max: Real,
}

/// `[attackers]` with `[attackers.ranges]` and `[attackers.fixed]`.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct AttackersFile {
    pub count: usize,
    pub v_max: Real,
    pub u_max: Real,
    #[serde(default = "drawn")]
    pub hidden: HiddenSource,
    #[serde(default)]
    pub ranges: RangesFile,
    #[serde(default)]
    pub fixed: FixedFile,
}

fn drawn() -> HiddenSource {
    HiddenSource::Drawn
}

/// `[attackers.ranges]`: Table II, each key optional.
#[derive(Clone, Copy, Debug, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub(super) struct RangesFile {
    pub k_ad: [Real; 2],
    pub k_ap: [Real; 2],
    pub k_aa: [Real; 2],
    pub r_aa_safe: [Real; 2],
    pub r_aa_avo: [Real; 2],
    pub r_ad_safe: [Real; 2],
    pub r_ad_avo: [Real; 2],
}

impl Default for RangesFile {
    fn default() -> Self {
        let d = HiddenRanges::default();
        Self {
            k_ad: d.k_ad,
            k_ap: d.k_ap,
            k_aa: d.k_aa,
            r_aa_safe: d.r_aa_safe,
            r_aa_avo: d.r_aa_avo,
            r_ad_safe: d.r_ad_safe,
            r_ad_avo: d.r_ad_avo,
        }
    }
}

impl From<RangesFile> for HiddenRanges {
    fn from(r: RangesFile) -> Self {
        Self {
            k_ad: r.k_ad,
            k_ap: r.k_ap,
            k_aa: r.k_aa,
            r_aa_safe: r.r_aa_safe,
            r_aa_avo: r.r_aa_avo,
            r_ad_safe: r.r_ad_safe,
            r_ad_avo: r.r_ad_avo,
        }
    }
}

/// `[attackers.fixed]`: the fixed set, each key optional.
#[derive(Clone, Copy, Debug, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub(super) struct FixedFile {
    pub k_ad: Real,
    pub k_ap: Real,
    pub k_aa: Real,
    pub r_aa_safe: Real,
    pub r_aa_avo: Real,
    pub r_ad_safe: Real,
    pub r_ad_avo: Real,
}

impl Default for FixedFile {
    fn default() -> Self {
        let d = AttackerParams::fixed();
        Self {
            k_ad: d.k_ad,
            k_ap: d.k_ap,
            k_aa: d.k_aa,
            r_aa_safe: d.r_aa_safe,
            r_aa_avo: d.r_aa_avo,
            r_ad_safe: d.r_ad_safe,
            r_ad_avo: d.r_ad_avo,
        }
    }
}

impl From<FixedFile> for AttackerParams {
    fn from(f: FixedFile) -> Self {
        Self {
            k_ad: f.k_ad,
            k_ap: f.k_ap,
            k_aa: f.k_aa,
            r_aa_safe: f.r_aa_safe,
            r_aa_avo: f.r_aa_avo,
            r_ad_safe: f.r_ad_safe,
            r_ad_avo: f.r_ad_avo,
        }
    }
}

/// `[protected]`.
#[derive(Clone, Copy, Debug, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub(super) struct ProtectedFile {
    pub centre: [Real; 2],
    pub radius: Real,
}

impl Default for ProtectedFile {
    fn default() -> Self {
        Self { centre: [0.0, 0.0], radius: 2.0 }
    }
}

/// `[safe]`: either `centre`, or `distance` and `bearing_spread_deg` (defaults [30, 40], 20).
#[derive(Clone, Copy, Debug, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub(super) struct SafeFile {
    pub radius: Real,
    pub centre: Option<[Real; 2]>,
    pub distance: Option<[Real; 2]>,
    pub bearing_spread_deg: Option<Real>,
}

impl Default for SafeFile {
    fn default() -> Self {
        Self { radius: 2.0, centre: None, distance: None, bearing_spread_deg: None }
    }
}

/// `[start]`, and `[start.explicit]` for a fixed start.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub(super) struct StartFile {
    pub init: InitKind,
    pub bearing_deg: [Real; 2],
    pub swarm_distance: [Real; 2],
    pub swarm_square_side: Real,
    pub swarm_shape: SwarmShapeFile,
    pub swarms: usize,
    pub swarm_separation_deg: [Real; 2],
    pub swarm_delay_s: Option<Real>,
    pub vee_spacing: Real,
    pub vee_half_angle_deg: Real,
    pub vee_jitter: Real,
    pub front_distance: [Real; 2],
    pub behind_distance: [Real; 2],
    pub lateral: Real,
    pub heading_jitter_deg: Real,
    pub chord: [Real; 2],
    pub opening_pi: [Real; 2],
    pub slot_jitter: Real,
    pub defender_separation: Real,
    pub max_attempts: usize,
    pub explicit: Option<ExplicitFile>,
}

impl Default for StartFile {
    fn default() -> Self {
        Self {
            init: InitKind::Mixed,
            bearing_deg: [0.0, 360.0],
            swarm_distance: [25.0, 30.0],
            swarm_square_side: 2.5,
            swarm_shape: SwarmShapeFile::Square,
            swarms: 1,
            swarm_separation_deg: [60.0, 120.0],
            swarm_delay_s: None,
            vee_spacing: 2.0,
            vee_half_angle_deg: 35.0,
            vee_jitter: 0.25,
            front_distance: [3.0, 8.0],
            behind_distance: [3.0, 6.0],
            lateral: 3.0,
            heading_jitter_deg: 10.0,
            chord: [1.0, 2.0],
            opening_pi: [0.45, 0.6],
            slot_jitter: 1.5,
            defender_separation: 0.5,
            max_attempts: 1000,
            explicit: None,
        }
    }
}

/// `[start] swarm_shape`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub(super) enum SwarmShapeFile {
    Square,
    Vee,
}

/// `[start.explicit]`: θ as [x, y, φ, ζ, β] (rad, policy scale) and one row per robot,
/// [x, y] (at rest) or [x, y, vx, vy].
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct ExplicitFile {
    pub formation: [Real; 5],
    pub defenders: Vec<Vec<Real>>,
    pub attackers: Vec<Vec<Real>>,
}

/// How an `[[obstacles]]` entry is placed.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub(super) enum PlacementFile {
    /// `centre = [x, y]`.
    #[default]
    World,
    /// `offset = [along, across]`.
    AttackFrame,
    /// `fraction = [lo, hi]` (default [0.4, 0.6]), `clearance` (default 1.0).
    BetweenSwarmAndSafe,
}

/// One `[[obstacles]]` entry.
#[derive(Clone, Copy, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct ObstacleFile {
    pub radius: Real,
    #[serde(default)]
    pub placement: PlacementFile,
    pub centre: Option<[Real; 2]>,
    pub offset: Option<[Real; 2]>,
    pub fraction: Option<[Real; 2]>,
    pub clearance: Option<Real>,
}
