//! Scenarios (SPEC.md §1, §11): the TOML files, their validation, `--set` overrides and
//! the sampling of initial conditions. OWNER: helper H3.
//!
//! `ScenarioFile` mirrors the TOML (`deny_unknown_fields`); `Scenario` is the validated
//! result; only `Scenario` leaves the module. Named scenarios are embedded from
//! `scenarios/*.toml` at the workspace root.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::attackers::{AttackerParams, HiddenRanges};
use crate::dynamics::{Limits, Robot};
use crate::formation::Formation;
use crate::geometry::Disk;
use crate::params::ModelParams;

/// Most defenders and attackers the constellation's fixed-size messages hold.
pub const MAX_DEFENDERS: usize = 64;
pub const MAX_ATTACKERS: usize = 32;

/// Where the formation starts relative to the swarm (SPEC.md §11 train).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum InitKind {
    Front,
    Behind,
    Mixed,
}

/// Whether the attackers' hidden parameters are the fixed set or drawn per episode.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum HiddenSource {
    Fixed,
    Drawn,
}

/// What went wrong with a scenario.
#[derive(Debug, thiserror::Error)]
pub enum ScenarioError {
    #[error("unknown scenario `{name}` (known: {known})")]
    Unknown { name: String, known: String },
    #[error("{path}: cannot read: {source}")]
    Read { path: PathBuf, source: std::io::Error },
    #[error("{origin}: {message}")]
    Parse { origin: String, message: String },
    #[error("{origin}: `{field}` = {value}: {reason}")]
    Invalid { origin: String, field: String, value: String, reason: String },
    #[error("{origin}: --set {assignment}: {reason}")]
    Override { origin: String, assignment: String, reason: String },
}

/// A validated scenario.
#[derive(Clone, Debug, PartialEq)]
pub struct Scenario {
    pub name: String,
    pub model: ModelParams,
    pub defender_count: usize,
    pub defender_limits: Limits,
    pub attacker_count: usize,
    pub attacker_limits: Limits,
    pub hidden: HiddenSource,
    pub hidden_ranges: HiddenRanges,
    pub fixed_params: AttackerParams,
    pub protected: Disk,
    /// Default initialisation for this scenario (front/behind/mixed).
    pub init: InitKind,
    // H3: start distributions, safe-area placement, obstacles, explicit starts.
}

/// One sampled start: everything a World needs to begin an episode.
#[derive(Clone, Debug, PartialEq)]
pub struct InitialState {
    pub formation: Formation,
    pub defenders: Vec<Robot>,
    pub attackers: Vec<Robot>,
    pub attacker_params: AttackerParams,
    pub safe: Disk,
    pub obstacles: Vec<Disk>,
    /// Front or Behind, as drawn (never Mixed).
    pub init: InitKind,
}

impl Scenario {
    /// Names of the embedded scenarios.
    pub fn builtin_names() -> Vec<&'static str> {
        todo!("H3")
    }

    /// An embedded scenario by name.
    pub fn builtin(name: &str) -> Result<Self, ScenarioError> {
        let _ = name;
        todo!("H3")
    }

    /// A scenario from a TOML file.
    pub fn load(path: &Path) -> Result<Self, ScenarioError> {
        let _ = path;
        todo!("H3")
    }

    /// A builtin name or a path to a file.
    pub fn resolve(name_or_path: &str) -> Result<Self, ScenarioError> {
        let _ = name_or_path;
        todo!("H3")
    }

    /// A scenario from TOML text, with `key.path=value` overrides applied before validation.
    pub fn parse(text: &str, origin: &str, overrides: &[String]) -> Result<Self, ScenarioError> {
        let _ = (text, origin, overrides);
        todo!("H3")
    }

    /// Samples one start (SPEC.md §11), passing the kinematic check; `init` overrides the
    /// scenario's default; `hidden` overrides the scenario's hidden-parameter source.
    pub fn sample_start(&self, rng: &mut impl rand::Rng, init: Option<InitKind>, hidden: Option<HiddenSource>) -> InitialState {
        let _ = (rng, init, hidden);
        todo!("H3")
    }
}
