//! Scenarios (SPEC.md §1, §11): the TOML files, their validation, `--set` overrides and
//! the sampling of initial conditions.
//!
//! - `file`: `ScenarioFile` mirrors the TOML (`deny_unknown_fields` everywhere); private;
//! - `validate`: `ScenarioFile` → [`Scenario`], every check naming origin, field, value, reason;
//! - `overrides`: `--set key.path=value` on the parsed TOML table, before deserialisation;
//! - [`sample`]: [`Scenario::sample_start`] and the kinematic check of SPEC.md §11;
//! - [`assignment`]: the O(n³) Hungarian algorithm that re-labels defenders to slots.
//!
//! Named scenarios are embedded from `scenarios/*.toml` at the workspace root:
//!
//! ```
//! use herding::scenario::Scenario;
//! use rand::SeedableRng;
//! let train = Scenario::builtin("train").unwrap();
//! assert_eq!((train.defender_count, train.attacker_count), (8, 3));
//! let big = Scenario::builtin_with("train", &["defenders.count=12".into()]).unwrap();
//! assert_eq!(big.defender_count, 12);
//! let start = big.sample_start(&mut rand_chacha::ChaCha8Rng::seed_from_u64(1), None, None);
//! assert_eq!(start.defenders.len(), 12);
//! ```

pub mod assignment;
mod file;
mod overrides;
pub mod sample;
mod validate;

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::attackers::{AttackerParams, HiddenRanges};
use crate::dynamics::{Limits, Robot};
use crate::formation::Formation;
use crate::geometry::Disk;
use crate::lab::LabScale;
use crate::math::{Real, Vec2};
use crate::params::ModelParams;
use crate::plant::PlantModel;

pub use sample::barrier_can_block;

/// Most defenders and attackers the constellation's fixed-size messages hold.
pub const MAX_DEFENDERS: usize = 64;
/// Most attackers the constellation's fixed-size messages hold.
pub const MAX_ATTACKERS: usize = 32;

/// Where the formation starts relative to the swarm (SPEC.md §11 train).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
pub enum InitKind {
    /// The formation between the protected area and the swarm (p_c between p_p and the swarm).
    Front,
    /// The formation on the far side of the protected area from the swarm.
    Behind,
    /// Front or behind, 50/50 per mission.
    Mixed,
}

impl InitKind {
    /// The name in files and outputs: "front", "behind", "mixed".
    pub fn name(self) -> &'static str {
        match self {
            InitKind::Front => "front",
            InitKind::Behind => "behind",
            InitKind::Mixed => "mixed",
        }
    }
}

/// Whether the attackers' hidden parameters are the fixed set or drawn per episode.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
pub enum HiddenSource {
    /// The scenario's fixed attacker parameters (SPEC.md §3; the first 2000 training episodes).
    Fixed,
    /// Drawn per mission from the scenario's ranges (Table II).
    Drawn,
}

/// What went wrong with a scenario.
#[derive(Debug, thiserror::Error)]
pub enum ScenarioError {
    /// No embedded scenario has this name (and no file has this path).
    #[error("unknown scenario `{name}` (known: {known})")]
    Unknown {
        /// The name or path asked for.
        name: String,
        /// The embedded scenario names, comma-separated.
        known: String,
    },
    /// The file could not be read.
    #[error("{path}: cannot read: {source}")]
    Read {
        /// The file that could not be read.
        path: PathBuf,
        /// The I/O error.
        source: std::io::Error,
    },
    /// The TOML is malformed, or has an unknown key or a wrongly typed value.
    #[error("{origin}: {message}")]
    Parse {
        /// The scenario's name or path.
        origin: String,
        /// What the TOML parser or deserialiser reported.
        message: String,
    },
    /// A value is out of its domain.
    #[error("{origin}: `{field}` = {value}: {reason}")]
    Invalid {
        /// The scenario's name or path.
        origin: String,
        /// The dotted key of the value.
        field: String,
        /// The offending value, Debug-formatted.
        value: String,
        /// Why it is out of its domain.
        reason: String,
    },
    /// A `--set` assignment is malformed or names a key that does not exist.
    #[error("{origin}: --set {assignment}: {reason}")]
    Override {
        /// The scenario's name or path.
        origin: String,
        /// The `key.path=value` assignment as given.
        assignment: String,
        /// Why it was rejected.
        reason: String,
    },
}

/// The distributions of a sampled start (SPEC.md §11 train); angles in rad, lengths in m.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StartDistribution {
    /// The attack bearing ψ of the swarm centre seen from p_p, U[lo, hi) ([0, 2π)).
    pub bearing: [Real; 2],
    /// |c − p_p| of the swarm centre, U[25, 30].
    pub swarm_distance: [Real; 2],
    /// Side of the axis-aligned square the attackers are uniform in (2.5; 2.5 sqrt(M/3) at scale).
    pub swarm_square_side: Real,
    /// How the attackers are laid out about the swarm centre (the square, or a V).
    pub swarm_shape: SwarmShape,
    /// K, the swarms the attackers come in (1; pattern-two: 2). Swarm k takes the k-th
    /// block of M/K attackers (the first ones one more when K does not divide M).
    pub swarms: usize,
    /// Swarm k's bearing is swarm k−1's plus U[lo, hi] (rad; pattern-two 60-120°).
    pub swarm_separation: [Real; 2],
    /// Sequential swarms (pattern-seq): swarm k ≥ 1 appears this long (s) after the swarm
    /// the team holds is first surrounded, and the whole team meets it
    /// ([`crate::world::sequential`]). `None`: every swarm is there from the start and the
    /// team splits into sub-groups (pattern-two).
    pub swarm_delay: Option<Real>,
    /// Front: p_c this far from p_p toward the swarm, U[3, 8].
    pub front_distance: [Real; 2],
    /// Behind: p_c this far from p_p away from the swarm, U[3, 6].
    pub behind_distance: [Real; 2],
    /// p_c lateral offset, U[−3, 3].
    pub lateral: Real,
    /// φ = bearing(p_c → c) + U[−10°, 10°].
    pub heading_jitter: Real,
    /// ζ (policy scale), U[1, 2].
    pub chord: [Real; 2],
    /// β (policy scale), U[0.45 π, 0.6 π].
    pub opening: [Real; 2],
    /// Each defender uniform in a box of ±1.5 about its slot.
    pub slot_jitter: Real,
    /// A defender's draw is repeated (up to 100 times) while it lies closer than this to an
    /// earlier one (0.5, above the collision band's r_lo = 0.4).
    pub defender_separation: Real,
    /// Draws before giving up on the kinematic check and placement (1000).
    pub max_attempts: usize,
}

/// How the attackers of a start come: one swarm, several at once (the team splits into
/// sub-groups, pattern-two) or several one after the other (pattern-seq).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SwarmArrival {
    /// One swarm (K = 1).
    Single,
    /// K swarms there from the start, one sub-group each ([`crate::world::split`]).
    AtOnce,
    /// K swarms, each after the one held is surrounded ([`crate::world::sequential`]).
    OneAfterAnother,
}

impl StartDistribution {
    /// How its attackers come, from `swarms` and `swarm_delay`.
    pub fn arrival(&self) -> SwarmArrival {
        match (self.swarms, self.swarm_delay) {
            (0 | 1, _) => SwarmArrival::Single,
            (_, None) => SwarmArrival::AtOnce,
            (_, Some(_)) => SwarmArrival::OneAfterAnother,
        }
    }
}

/// How a sampled swarm is laid out about its centre.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum SwarmShape {
    /// Each attacker uniform in the square of side `swarm_square_side` (SPEC.md §11 train).
    Square,
    /// A V pointing at the protected area (pattern-v, paper Fig. 10 (a)): one attacker at
    /// the apex, the others in turn on the two arms, `spacing` apart along each arm, the
    /// arms `half_angle` either side of the bearing away from p_p; each attacker then
    /// moved uniformly within ± `jitter` per axis, and the whole V placed so that its
    /// mean is the drawn swarm centre.
    Vee {
        /// Distance between neighbours along an arm, m.
        spacing: Real,
        /// Angle of each arm from the line p_p → swarm centre, rad.
        half_angle: Real,
        /// Uniform per-axis jitter of each attacker, m.
        jitter: Real,
    },
}

/// Where the safe area goes.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum SafePlacement {
    /// A fixed disk.
    Fixed(Disk),
    /// At distance U[lo, hi] from p_p along the attack bearing ± `bearing_spread` (rad).
    AlongBearing {
        /// [lo, hi] of the distance of p_s from p_p, m (default [30, 40]).
        distance: [Real; 2],
        /// Half-width of the uniform bearing offset, rad (default 20°).
        bearing_spread: Real,
        /// ρ_s: radius of the safe area, m.
        radius: Real,
    },
}

/// Where one obstacle goes.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ObstaclePlacement {
    /// A fixed centre, m.
    World(Vec2),
    /// (along, across) in the attack frame: p_p + along e(ψ) + across e(ψ + π/2), m.
    AttackFrame {
        /// Distance from p_p along the attack bearing ψ, m.
        along: Real,
        /// Distance from p_p perpendicular to ψ (to its left), m.
        across: Real,
    },
    /// On the segment from the swarm's start centre to p_s at fraction U[lo, hi], at least
    /// `clearance` m clear of the swarm's square (its circumscribed circle) and the safe area.
    BetweenSwarmAndSafe {
        /// [lo, hi] of the fraction of the way from the swarm's start centre to p_s.
        fraction: [Real; 2],
        /// Least gap to the swarm's square and to the safe area, m.
        clearance: Real,
    },
}

/// One circular obstacle of a scenario.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ObstacleSpec {
    /// m
    pub radius: Real,
    /// Where it goes.
    pub placement: ObstaclePlacement,
}

/// A start given state by state (identical-start comparisons).
#[derive(Clone, Debug, PartialEq)]
pub struct ExplicitStart {
    /// θ at policy scale.
    pub formation: Formation,
    /// Defender states in ring order.
    pub defenders: Vec<Robot>,
    /// Attacker states.
    pub attackers: Vec<Robot>,
}

/// A validated scenario.
#[derive(Clone, Debug, PartialEq)]
pub struct Scenario {
    /// The scenario's name.
    pub name: String,
    /// One paragraph on what the scenario is for.
    pub description: String,
    /// Model constants (SPEC.md §1, §12), defaults overridden by `[model]`.
    pub model: ModelParams,
    /// N
    pub defender_count: usize,
    /// v_d, u_d.
    pub defender_limits: Limits,
    /// M
    pub attacker_count: usize,
    /// v_a, u_a.
    pub attacker_limits: Limits,
    /// Fixed or drawn hidden parameters.
    pub hidden: HiddenSource,
    /// Table II ranges for `Drawn`.
    pub hidden_ranges: HiddenRanges,
    /// The set for `Fixed`.
    pub fixed_params: AttackerParams,
    /// p_p, ρ_p.
    pub protected: Disk,
    /// Default initialisation for this scenario (front/behind/mixed).
    pub init: InitKind,
    /// The start distributions.
    pub start: StartDistribution,
    /// Where the safe area goes.
    pub safe: SafePlacement,
    /// The obstacles.
    pub obstacles: Vec<ObstacleSpec>,
    /// A fixed start replacing the distributions, if given.
    pub explicit: Option<ExplicitStart>,
    /// How the robots move (`[plant]`; the double integrator by default).
    pub plant: PlantModel,
    /// The lab's units when the scene is a lab scene (`[lab]`, SPEC.md §10).
    pub lab: Option<LabScale>,
}

/// One sampled start: everything a World needs to begin an episode.
#[derive(Clone, Debug, PartialEq)]
pub struct InitialState {
    /// θ at policy scale, the same for every defender.
    pub formation: Formation,
    /// Defender states in ring order.
    pub defenders: Vec<Robot>,
    /// Attacker states.
    pub attackers: Vec<Robot>,
    /// The swarm's hidden parameters for this episode.
    pub attacker_params: AttackerParams,
    /// p_s, ρ_s.
    pub safe: Disk,
    /// The obstacles, placed.
    pub obstacles: Vec<Disk>,
    /// Front or Behind, as drawn (never Mixed).
    pub init: InitKind,
    /// With several swarms, the sub-group of each (empty for one swarm and one team).
    pub groups: Vec<GroupStart>,
    /// With sequential swarms, the attackers of each later swarm (indices into
    /// [`InitialState::attackers`]) in the order they appear; empty otherwise. Until it
    /// appears, a later swarm is not in the mission.
    pub waves: Vec<Vec<usize>>,
}

/// One sub-group of a team split over several swarms (SPEC.md §11 pattern-two): its
/// defenders, its swarm, its formation and its safe area.
#[derive(Clone, Debug, PartialEq)]
pub struct GroupStart {
    /// Indices into [`InitialState::defenders`], in the sub-group's ring order.
    pub defenders: Vec<usize>,
    /// Indices into [`InitialState::attackers`]: its swarm.
    pub attackers: Vec<usize>,
    /// The sub-group's θ at policy scale.
    pub formation: Formation,
    /// The safe area its swarm is herded into (along its swarm's bearing).
    pub safe: Disk,
}

/// The embedded scenarios, by name.
const BUILTIN: [(&str, &str); 12] = [
    ("train", include_str!("../../../scenarios/train.toml")),
    ("compare-c1", include_str!("../../../scenarios/compare-c1.toml")),
    ("compare-c2", include_str!("../../../scenarios/compare-c2.toml")),
    ("scale-15v10", include_str!("../../../scenarios/scale-15v10.toml")),
    ("scale-30v15", include_str!("../../../scenarios/scale-30v15.toml")),
    ("scale-40v15", include_str!("../../../scenarios/scale-40v15.toml")),
    ("scale-50v20", include_str!("../../../scenarios/scale-50v20.toml")),
    ("pattern-v", include_str!("../../../scenarios/pattern-v.toml")),
    ("pattern-two", include_str!("../../../scenarios/pattern-two.toml")),
    ("pattern-seq", include_str!("../../../scenarios/pattern-seq.toml")),
    ("lab-6v2", include_str!("../../../scenarios/lab-6v2.toml")),
    ("lab-7v3", include_str!("../../../scenarios/lab-7v3.toml")),
];

impl Scenario {
    /// Names of the embedded scenarios.
    pub fn builtin_names() -> Vec<&'static str> {
        BUILTIN.iter().map(|(name, _)| *name).collect()
    }

    /// The TOML text of an embedded scenario.
    pub fn builtin_text(name: &str) -> Option<&'static str> {
        BUILTIN.iter().find(|(n, _)| *n == name).map(|(_, text)| *text)
    }

    /// An embedded scenario by name.
    pub fn builtin(name: &str) -> Result<Self, ScenarioError> {
        Self::builtin_with(name, &[])
    }

    /// An embedded scenario by name, with `key.path=value` overrides.
    pub fn builtin_with(name: &str, overrides: &[String]) -> Result<Self, ScenarioError> {
        let text = Self::builtin_text(name).ok_or_else(|| ScenarioError::Unknown {
            name: name.to_string(),
            known: Self::builtin_names().join(", "),
        })?;
        Self::parse(text, name, overrides)
    }

    /// A scenario from a TOML file.
    pub fn load(path: &Path) -> Result<Self, ScenarioError> {
        Self::load_with(path, &[])
    }

    /// A scenario from a TOML file, with `key.path=value` overrides.
    pub fn load_with(path: &Path, overrides: &[String]) -> Result<Self, ScenarioError> {
        let text =
            std::fs::read_to_string(path).map_err(|source| ScenarioError::Read { path: path.to_path_buf(), source })?;
        Self::parse(&text, &path.display().to_string(), overrides)
    }

    /// A builtin name or a path to a file.
    pub fn resolve(name_or_path: &str) -> Result<Self, ScenarioError> {
        Self::resolve_with(name_or_path, &[])
    }

    /// A builtin name or a path to a file, with `key.path=value` overrides.
    pub fn resolve_with(name_or_path: &str, overrides: &[String]) -> Result<Self, ScenarioError> {
        if Self::builtin_text(name_or_path).is_some() {
            return Self::builtin_with(name_or_path, overrides);
        }
        let path = Path::new(name_or_path);
        if path.exists() {
            Self::load_with(path, overrides)
        } else {
            Err(ScenarioError::Unknown { name: name_or_path.to_string(), known: Self::builtin_names().join(", ") })
        }
    }

    /// A scenario from TOML text, with `key.path=value` overrides applied before validation;
    /// `origin` (a name or path) prefixes every error.
    pub fn parse(text: &str, origin: &str, overrides: &[String]) -> Result<Self, ScenarioError> {
        let file = overrides::parse_with_overrides(text, origin, overrides)?;
        validate::validate(file, origin)
    }

    /// Samples one start (SPEC.md §11), passing the kinematic check; `init` overrides the
    /// scenario's default; `hidden` overrides the scenario's hidden-parameter source.
    pub fn sample_start(
        &self,
        rng: &mut impl rand::Rng,
        init: Option<InitKind>,
        hidden: Option<HiddenSource>,
    ) -> InitialState {
        sample::sample_start(self, rng, init, hidden)
    }
}

#[cfg(test)]
mod tests;
