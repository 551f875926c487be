//! Checkpoints: a directory holding the actor (and optionally the critics) as burn
//! burnpack files plus a JSON metadata file that says how to use them.
//!
//! ```text
//! <dir>/metadata.json   CheckpointMetadata (serde)
//! <dir>/actor.bpk       Actor   (Module::save_file)
//! <dir>/critics.bpk     CriticSet, when saved
//! ```
//! Loading checks everything it can: a missing file names its path, an unreadable or
//! corrupt file says so, and metadata that disagrees with the weights or with what
//! the caller expects (dimensions, bounds) is a [`CheckpointError::Mismatch`].

use std::path::{Path, PathBuf};

use burn::module::Module;
use burn::store::{ModuleRecord, RecordError};
use burn::tensor::Bytes;
use serde::{Deserialize, Serialize};
use thiserror::Error;

use crate::learner::Algorithm;
use crate::network::{Actor, ComputeBackend, CriticSet, NetworkShape};
use crate::normalise::FeatureBounds;
use crate::reward::RewardVariant;

/// Version of the checkpoint layout written by this crate.
pub const CHECKPOINT_FORMAT_VERSION: u32 = 1;
/// The metadata file's name.
pub const METADATA_FILE: &str = "metadata.json";
/// The actor file's name.
pub const ACTOR_FILE: &str = "actor.bpk";
/// The critics file's name.
pub const CRITICS_FILE: &str = "critics.bpk";

/// Why a checkpoint could not be saved or loaded.
#[derive(Debug, Error)]
pub enum CheckpointError {
    /// A file of the checkpoint does not exist.
    #[error("checkpoint file {path} does not exist")]
    Missing {
        /// The missing file.
        path: PathBuf,
    },
    /// A file exists but cannot be read as what it should hold.
    #[error("checkpoint file {path} is corrupt or unreadable: {reason}")]
    Corrupt {
        /// The bad file.
        path: PathBuf,
        /// What went wrong.
        reason: String,
    },
    /// The checkpoint disagrees with itself or with what the caller needs.
    #[error("checkpoint {path} does not match: {field} is {found}, expected {expected}")]
    Mismatch {
        /// The checkpoint directory.
        path: PathBuf,
        /// The disagreeing item.
        field: String,
        /// What was required.
        expected: String,
        /// What the checkpoint holds.
        found: String,
    },
    /// A file could not be written.
    #[error("cannot write checkpoint file {path}: {reason}")]
    Write {
        /// The file.
        path: PathBuf,
        /// What went wrong.
        reason: String,
    },
}

/// How a checkpoint was trained and how its networks must be fed.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CheckpointMetadata {
    /// [`CHECKPOINT_FORMAT_VERSION`] at writing.
    pub format_version: u32,
    /// The network sizes.
    pub network: NetworkShape,
    /// Normalisation bounds of each state feature (length `network.state_dim`).
    pub state_bounds: Vec<FeatureBounds>,
    /// Scale of each action component, the bound the tanh output is multiplied by
    /// (length `network.action_dim`; herding: 1.5, 1.5, 0.25, 0.4, 2/3).
    pub action_scale: Vec<f64>,
    /// N_π, the team size the policy was trained on.
    pub team_size: usize,
    /// The reward used in training.
    pub reward_variant: RewardVariant,
    /// DDPG or TD3 (TD3+BC and BC-initialised runs say so in `notes`).
    pub algorithm: Algorithm,
    /// The training seed.
    pub seed: u64,
    /// The command line that trained it.
    pub command_line: String,
    /// The source revision it was trained from (given by the caller).
    pub git_revision: String,
    /// Training episodes completed.
    pub episodes: usize,
    /// Whether the state observed v_rel (false: the "without velocity observation" variant).
    pub velocity_observation: bool,
    /// Free-form notes (e.g. "td3+bc alpha 2.5, bc from scripted").
    #[serde(default)]
    pub notes: String,
}

impl CheckpointMetadata {
    /// Checks that the lengths of the bounds agree with the network shape.
    pub fn validate(&self, dir: &Path) -> Result<(), CheckpointError> {
        if self.format_version != CHECKPOINT_FORMAT_VERSION {
            return Err(mismatch(dir, "format_version", CHECKPOINT_FORMAT_VERSION, self.format_version));
        }
        if self.state_bounds.len() != self.network.state_dim {
            return Err(mismatch(dir, "number of state bounds", self.network.state_dim, self.state_bounds.len()));
        }
        if self.action_scale.len() != self.network.action_dim {
            return Err(mismatch(dir, "number of action scales", self.network.action_dim, self.action_scale.len()));
        }
        Ok(())
    }

    /// Checks that the networks have the sizes the caller needs.
    pub fn require_shape(&self, dir: &Path, shape: NetworkShape) -> Result<(), CheckpointError> {
        if self.network.state_dim != shape.state_dim {
            return Err(mismatch(dir, "state dimension", shape.state_dim, self.network.state_dim));
        }
        if self.network.action_dim != shape.action_dim {
            return Err(mismatch(dir, "action dimension", shape.action_dim, self.network.action_dim));
        }
        if self.network.hidden != shape.hidden {
            return Err(mismatch(dir, "hidden width", shape.hidden, self.network.hidden));
        }
        Ok(())
    }
}

fn mismatch(dir: &Path, field: &str, expected: impl ToString, found: impl ToString) -> CheckpointError {
    CheckpointError::Mismatch {
        path: dir.to_path_buf(),
        field: field.to_string(),
        expected: expected.to_string(),
        found: found.to_string(),
    }
}

/// A loaded checkpoint, networks on the plain device of the chosen backend.
#[derive(Debug)]
pub struct Checkpoint {
    /// Where it was loaded from.
    pub dir: PathBuf,
    /// Its metadata.
    pub metadata: CheckpointMetadata,
    /// The actor.
    pub actor: Actor,
    /// The critics, when they were saved.
    pub critics: Option<CriticSet>,
}

/// Writes `metadata`, the actor and (optionally) the critics into `dir`, creating it.
pub fn save_checkpoint(
    dir: &Path,
    metadata: &CheckpointMetadata,
    actor: &Actor,
    critics: Option<&CriticSet>,
) -> Result<(), CheckpointError> {
    metadata.validate(dir)?;
    if actor.shape() != metadata.network {
        return Err(mismatch(dir, "actor shape", format!("{:?}", metadata.network), format!("{:?}", actor.shape())));
    }
    let write_error = |path: &Path, reason: String| CheckpointError::Write { path: path.to_path_buf(), reason };
    std::fs::create_dir_all(dir).map_err(|e| write_error(dir, e.to_string()))?;
    let meta_path = dir.join(METADATA_FILE);
    let json = serde_json::to_string_pretty(metadata).map_err(|e| write_error(&meta_path, e.to_string()))?;
    std::fs::write(&meta_path, json).map_err(|e| write_error(&meta_path, e.to_string()))?;
    let actor_path = dir.join(ACTOR_FILE);
    actor.valid().save_file(&actor_path).map_err(|e| write_error(&actor_path, format!("{e:?}")))?;
    if let Some(critics) = critics {
        let critics_path = dir.join(CRITICS_FILE);
        critics.valid().save_file(&critics_path).map_err(|e| write_error(&critics_path, format!("{e:?}")))?;
    }
    Ok(())
}

/// Reads and validates the metadata of the checkpoint in `dir`.
pub fn load_metadata(dir: &Path) -> Result<CheckpointMetadata, CheckpointError> {
    let path = dir.join(METADATA_FILE);
    if !path.is_file() {
        return Err(CheckpointError::Missing { path });
    }
    let text = std::fs::read_to_string(&path)
        .map_err(|e| CheckpointError::Corrupt { path: path.clone(), reason: e.to_string() })?;
    parse_metadata(&text, dir)
}

/// Parses and validates metadata read from the checkpoint `dir`.
fn parse_metadata(text: &str, dir: &Path) -> Result<CheckpointMetadata, CheckpointError> {
    let path = dir.join(METADATA_FILE);
    let metadata: CheckpointMetadata =
        serde_json::from_str(text).map_err(|e| CheckpointError::Corrupt { path, reason: e.to_string() })?;
    metadata.validate(dir)?;
    Ok(metadata)
}

/// Reads a burnpack module file.
fn read_module_file(path: &Path) -> Result<Vec<u8>, CheckpointError> {
    if !path.is_file() {
        return Err(CheckpointError::Missing { path: path.to_path_buf() });
    }
    std::fs::read(path).map_err(|e| CheckpointError::Corrupt { path: path.to_path_buf(), reason: e.to_string() })
}

/// Loads the burnpack `bytes` (of the file `path`) into `template`, turning every failure
/// (including a panic inside the decoder) into a [`CheckpointError`].
fn load_module<M: Module>(template: M, bytes: Vec<u8>, path: &Path) -> Result<M, CheckpointError> {
    let result = std::panic::catch_unwind(std::panic::AssertUnwindSafe(move || {
        ModuleRecord::from_bytes(Bytes::from_bytes_vec(bytes)).and_then(|record| template.try_load_record(record))
    }));
    match result {
        Ok(Ok(module)) => Ok(module),
        Ok(Err(RecordError::Validation(reason))) => Err(CheckpointError::Mismatch {
            path: path.to_path_buf(),
            field: "weights".into(),
            expected: "the network shape in the metadata".into(),
            found: reason,
        }),
        Ok(Err(e)) => Err(CheckpointError::Corrupt { path: path.to_path_buf(), reason: e.to_string() }),
        Err(_) => Err(CheckpointError::Corrupt { path: path.to_path_buf(), reason: "the decoder panicked".into() }),
    }
}

/// The checkpoint `dir` from its metadata and module bytes, on `backend`'s plain device.
fn assemble(
    dir: &Path,
    metadata: CheckpointMetadata,
    actor: Vec<u8>,
    critics: Option<Vec<u8>>,
    backend: ComputeBackend,
) -> Result<Checkpoint, CheckpointError> {
    let device = backend.device();
    let actor = load_module(Actor::new(metadata.network, 0, &device), actor, &dir.join(ACTOR_FILE))?;
    if actor.shape() != metadata.network {
        return Err(mismatch(dir, "actor weights", format!("{:?}", metadata.network), format!("{:?}", actor.shape())));
    }
    let critics = match critics {
        Some(bytes) => {
            let count = match metadata.algorithm {
                Algorithm::Ddpg => 1,
                Algorithm::Td3 => 2,
            };
            let template = CriticSet::new(metadata.network, count, 0, &device);
            Some(load_module(template, bytes, &dir.join(CRITICS_FILE))?)
        }
        None => None,
    };
    Ok(Checkpoint { dir: dir.to_path_buf(), metadata, actor, critics })
}

/// Loads the checkpoint in `dir` onto `backend`'s plain device; the critics are loaded
/// when the file exists. The actor's sizes are checked against the metadata.
pub fn load_checkpoint(dir: &Path, backend: ComputeBackend) -> Result<Checkpoint, CheckpointError> {
    let metadata = load_metadata(dir)?;
    let actor = read_module_file(&dir.join(ACTOR_FILE))?;
    let critics_path = dir.join(CRITICS_FILE);
    let critics = if critics_path.is_file() { Some(read_module_file(&critics_path)?) } else { None };
    assemble(dir, metadata, actor, critics, backend)
}

/// The shipped policy, `models/policy` of the repository, embedded in every binary that
/// links this crate (about 77 kB), so that an installed `herd` and its stage programs need
/// no source tree. Its name in messages is [`SHIPPED_MODEL_NAME`].
pub mod shipped {
    /// `models/policy/metadata.json`.
    pub const METADATA: &str = include_str!("../../models/policy/metadata.json");
    /// `models/policy/actor.bpk`.
    pub const ACTOR: &[u8] = include_bytes!("../../models/policy/actor.bpk");
}

/// How the embedded shipped model is named in messages and in `Checkpoint::dir`.
pub const SHIPPED_MODEL_NAME: &str = "models/policy (the shipped model, embedded)";

/// The shipped policy for large teams, `models/policy-scale` of the repository (trained over
/// teams of 8, 15, 30, 40 and 50), embedded beside [`shipped`]: without `--model`, a team
/// of [`LARGE_TEAM_SIZE`] defenders or more runs it instead of `models/policy`
/// ([`crate::strategy::PolicyStrategy::with_larger_teams`]).
pub mod shipped_for_large_teams {
    /// `models/policy-scale/metadata.json`.
    pub const METADATA: &str = include_str!("../../models/policy-scale/metadata.json");
    /// `models/policy-scale/actor.bpk`.
    pub const ACTOR: &[u8] = include_bytes!("../../models/policy-scale/actor.bpk");
}

/// How the embedded policy for large teams is named in messages and in `Checkpoint::dir`.
pub const SHIPPED_LARGE_TEAM_MODEL_NAME: &str = "models/policy-scale (the shipped model for large teams, embedded)";

/// From this many defenders on, the shipped policy is [`shipped_for_large_teams`]. Below
/// it, `models/policy` is better where both were measured (RESULTS.md §7: 9 + 5 in a V
/// 98 % against 78 %, the lab's 7 + 3, 8 + 3 without the Kalman filter); from 10 on,
/// the team-size policy is (Table IV's rows of 10, 12 and 14 defenders, Table V).
pub const LARGE_TEAM_SIZE: usize = 10;

/// Loads the embedded shipped policy ([`shipped`]) onto `backend`'s plain device.
pub fn load_shipped(backend: ComputeBackend) -> Result<Checkpoint, CheckpointError> {
    let dir = Path::new(SHIPPED_MODEL_NAME);
    let metadata = parse_metadata(shipped::METADATA, dir)?;
    assemble(dir, metadata, shipped::ACTOR.to_vec(), None, backend)
}

/// Loads the embedded shipped policy for large teams ([`shipped_for_large_teams`]).
pub fn load_shipped_for_large_teams(backend: ComputeBackend) -> Result<Checkpoint, CheckpointError> {
    let dir = Path::new(SHIPPED_LARGE_TEAM_MODEL_NAME);
    let metadata = parse_metadata(shipped_for_large_teams::METADATA, dir)?;
    assemble(dir, metadata, shipped_for_large_teams::ACTOR.to_vec(), None, backend)
}

/// The checkpoint folder `model`, or the embedded shipped model when `None`.
pub fn load_model(model: Option<&Path>, backend: ComputeBackend) -> Result<Checkpoint, CheckpointError> {
    match model {
        Some(dir) => load_checkpoint(dir, backend),
        None => load_shipped(backend),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::inference::ActorInference;
    use crate::state_encoding::StateBounds;

    /// The actor's output on one fixed state.
    fn output_on_a_state(checkpoint: &Checkpoint) -> Vec<f32> {
        let state: Vec<f32> = (0..12).map(|k| (k as f32 - 6.0) / 7.0).collect();
        ActorInference::from_actor(&checkpoint.actor).act(&state)
    }

    /// Checks that `embedded` is the checkpoint of `models/<folder>`: the same metadata and
    /// the same actor output.
    fn assert_embedded_is_the_folder(embedded: &Checkpoint, folder: &str) {
        let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../models").join(folder);
        let on_disk = load_checkpoint(&dir, ComputeBackend::default()).unwrap();
        assert_eq!(embedded.metadata, on_disk.metadata, "{folder}");
        assert_eq!(embedded.metadata.network, NetworkShape::default(), "{folder}");
        assert_eq!(output_on_a_state(embedded), output_on_a_state(&on_disk), "{folder}");
        assert!(embedded.dir.display().to_string().contains("embedded"), "{folder}");
    }

    #[test]
    fn the_embedded_shipped_models_are_the_ones_in_models_policy_and_policy_scale() {
        let shipped = load_shipped(ComputeBackend::default()).unwrap();
        assert_embedded_is_the_folder(&shipped, "policy");
        let large = load_shipped_for_large_teams(ComputeBackend::default()).unwrap();
        assert_embedded_is_the_folder(&large, "policy-scale");
        assert_ne!(output_on_a_state(&shipped), output_on_a_state(&large), "two different actors");
        assert!(large.dir.display().to_string().contains("large teams"));
    }

    #[test]
    fn every_model_folder_of_the_repository_loads_with_its_metadata() {
        let models = Path::new(env!("CARGO_MANIFEST_DIR")).join("../models");
        let mut folders: Vec<PathBuf> =
            std::fs::read_dir(&models).unwrap().map(|e| e.unwrap().path()).filter(|p| p.is_dir()).collect();
        folders.sort();
        assert!(folders.len() >= 3, "models/ holds {folders:?}");
        for dir in folders {
            let loaded = load_checkpoint(&dir, ComputeBackend::default()).unwrap_or_else(|e| panic!("{e}"));
            let meta = &loaded.metadata;
            assert_eq!(meta.network, NetworkShape::default(), "{}", dir.display());
            assert_eq!(meta.team_size, 8, "{}: N_pi of the transfer", dir.display());
            assert!(meta.command_line.contains("train"), "{}: how to train it again", dir.display());
            assert!(dir.join("README.md").is_file(), "{} has no README.md", dir.display());
        }
    }

    fn scratch_dir(name: &str) -> PathBuf {
        let dir = std::env::temp_dir().join(format!("herding-policy-{}-{name}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        dir
    }

    fn metadata() -> CheckpointMetadata {
        CheckpointMetadata {
            format_version: CHECKPOINT_FORMAT_VERSION,
            network: NetworkShape::default(),
            state_bounds: StateBounds::default().features.to_vec(),
            action_scale: vec![1.5, 1.5, 0.25, 0.4, 2.0 / 3.0],
            team_size: 8,
            reward_variant: RewardVariant::StateDependent,
            algorithm: Algorithm::Td3,
            seed: 7,
            command_line: "herd train --seed 7".into(),
            git_revision: "abc123".into(),
            episodes: 12,
            velocity_observation: true,
            notes: String::new(),
        }
    }

    #[test]
    fn save_then_load_gives_identical_actions_and_metadata() {
        let dir = scratch_dir("roundtrip");
        let dev = ComputeBackend::default().device();
        let actor = Actor::new(NetworkShape::default(), 21, &dev);
        let critics = CriticSet::new(NetworkShape::default(), 2, 3, &dev);
        save_checkpoint(&dir, &metadata(), &actor, Some(&critics)).unwrap();
        let loaded = load_checkpoint(&dir, ComputeBackend::default()).unwrap();
        assert_eq!(loaded.metadata, metadata());
        assert_eq!(loaded.critics.as_ref().map(|c| c.len()), Some(2));
        let state: Vec<f32> = (0..12).map(|k| (k as f32 - 6.0) / 6.0).collect();
        let before = ActorInference::from_actor(&actor);
        let after = ActorInference::from_actor(&loaded.actor);
        assert_eq!(before.act(&state), after.act(&state));
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn missing_checkpoint_names_the_path() {
        let dir = scratch_dir("missing");
        let err = load_checkpoint(&dir, ComputeBackend::default()).unwrap_err();
        assert!(matches!(&err, CheckpointError::Missing { path } if path.ends_with(METADATA_FILE)));
        assert!(err.to_string().contains(&dir.display().to_string()));
        // Metadata present, actor missing.
        let actor = Actor::new(NetworkShape::default(), 1, &ComputeBackend::default().device());
        save_checkpoint(&dir, &metadata(), &actor, None).unwrap();
        std::fs::remove_file(dir.join(ACTOR_FILE)).unwrap();
        let err = load_checkpoint(&dir, ComputeBackend::default()).unwrap_err();
        assert!(matches!(&err, CheckpointError::Missing { path } if path.ends_with(ACTOR_FILE)));
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn corrupt_files_are_reported_as_corrupt() {
        let dir = scratch_dir("corrupt");
        let actor = Actor::new(NetworkShape::default(), 1, &ComputeBackend::default().device());
        save_checkpoint(&dir, &metadata(), &actor, None).unwrap();
        std::fs::write(dir.join(ACTOR_FILE), b"not a burnpack file at all").unwrap();
        let err = load_checkpoint(&dir, ComputeBackend::default()).unwrap_err();
        assert!(matches!(&err, CheckpointError::Corrupt { path, .. } if path.ends_with(ACTOR_FILE)), "{err}");
        std::fs::write(dir.join(METADATA_FILE), b"{ \"format_version\": ").unwrap();
        let err = load_checkpoint(&dir, ComputeBackend::default()).unwrap_err();
        assert!(matches!(&err, CheckpointError::Corrupt { path, .. } if path.ends_with(METADATA_FILE)), "{err}");
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn metadata_disagreeing_with_weights_or_caller_is_a_mismatch() {
        let dir = scratch_dir("mismatch");
        let actor = Actor::new(NetworkShape::default(), 1, &ComputeBackend::default().device());
        save_checkpoint(&dir, &metadata(), &actor, None).unwrap();
        // The caller needs a different state dimension.
        let meta = load_metadata(&dir).unwrap();
        let wanted = NetworkShape { state_dim: 9, ..NetworkShape::default() };
        assert!(matches!(meta.require_shape(&dir, wanted), Err(CheckpointError::Mismatch { .. })));
        // Metadata claims a wider network than the weights hold.
        let mut wide = metadata();
        wide.network.hidden = 64;
        std::fs::write(dir.join(METADATA_FILE), serde_json::to_string(&wide).unwrap()).unwrap();
        let err = load_checkpoint(&dir, ComputeBackend::default()).unwrap_err();
        assert!(matches!(&err, CheckpointError::Mismatch { field, .. } if field == "weights"), "{err}");
        // Bounds of the wrong length.
        let mut short = metadata();
        short.state_bounds.pop();
        std::fs::write(dir.join(METADATA_FILE), serde_json::to_string(&short).unwrap()).unwrap();
        let err = load_checkpoint(&dir, ComputeBackend::default()).unwrap_err();
        assert!(matches!(&err, CheckpointError::Mismatch { field, .. } if field.contains("state bounds")), "{err}");
        let _ = std::fs::remove_dir_all(&dir);
    }
}
