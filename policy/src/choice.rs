//! Which strategy the defenders run, chosen by name on a command line or in a
//! constellation file, and built the same way by `herd` and by the defender processes.

use std::path::{Path, PathBuf};

use herding::scripted::ScriptedStrategy;
use herding::world::DefenderStrategy;
use serde::{Deserialize, Serialize};

use crate::checkpoint::{CheckpointError, load_checkpoint};
use crate::network::ComputeBackend;
use crate::strategy::PolicyStrategy;

/// `scripted` (the hand-written reference) or `policy` (a trained actor).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum StrategyKind {
    #[default]
    Policy,
    Scripted,
}

/// The folder of the shipped model, `models/policy` at the workspace root.
pub fn shipped_model_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..").join("models").join("policy")
}

/// A strategy of `kind`; `model` is the checkpoint folder of a policy (default: the shipped one).
pub fn build_strategy(
    kind: StrategyKind,
    model: Option<&Path>,
) -> Result<Box<dyn DefenderStrategy + Send>, CheckpointError> {
    match kind {
        StrategyKind::Scripted => Ok(Box::new(ScriptedStrategy::default())),
        StrategyKind::Policy => {
            let dir = model.map(Path::to_path_buf).unwrap_or_else(shipped_model_dir);
            let checkpoint = load_checkpoint(&dir, ComputeBackend::default())?;
            Ok(Box::new(PolicyStrategy::from_checkpoint(&checkpoint)?))
        }
    }
}
