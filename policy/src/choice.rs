//! Which strategy the defenders run, chosen by name on a command line or in a
//! constellation file, and built the same way by `herd` and by the defender processes.
//!
//! A [`Strategy`] is loaded once (the policy's checkpoint is read and checked there) and
//! then gives each mission, trial or process its own [`Strategy::instance`] (strategies
//! keep per-mission state).

use std::path::Path;

use herding::scripted::ScriptedStrategy;
use herding::world::DefenderStrategy;
use serde::{Deserialize, Serialize};

use crate::checkpoint::{CheckpointError, load_model};
use crate::network::ComputeBackend;
use crate::strategy::PolicyStrategy;

/// `scripted` (the hand-written reference) or `policy` (a trained actor).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
pub enum StrategyKind {
    /// The learned policy.
    #[default]
    Policy,
    /// The hand-written formation script (the non-learned reference).
    Scripted,
}

impl StrategyKind {
    /// The name used on the command line and in outputs.
    pub fn name(self) -> &'static str {
        match self {
            StrategyKind::Policy => "policy",
            StrategyKind::Scripted => "scripted",
        }
    }
}

/// A strategy ready to hand out instances.
#[derive(Clone, Debug)]
pub enum Strategy {
    /// The hand-written script.
    Scripted,
    /// A trained actor with its encoding.
    Policy(Box<PolicyStrategy>),
}

impl Strategy {
    /// The strategy of `kind`; `model` is the checkpoint folder of a policy (`None`: the
    /// shipped model embedded in the binary).
    pub fn load(kind: StrategyKind, model: Option<&Path>) -> Result<Self, CheckpointError> {
        Ok(match kind {
            StrategyKind::Scripted => Strategy::Scripted,
            StrategyKind::Policy => {
                let checkpoint = load_model(model, ComputeBackend::default())?;
                Strategy::Policy(Box::new(PolicyStrategy::from_checkpoint(&checkpoint)?))
            }
        })
    }

    /// Which kind it is.
    pub fn kind(&self) -> StrategyKind {
        match self {
            Strategy::Scripted => StrategyKind::Scripted,
            Strategy::Policy(_) => StrategyKind::Policy,
        }
    }

    /// A fresh instance for one mission (reset it with the mission's context).
    pub fn instance(&self) -> Box<dyn DefenderStrategy + Send> {
        match self {
            Strategy::Scripted => Box::new(ScriptedStrategy::default()),
            Strategy::Policy(policy) => Box::new(policy.as_ref().clone()),
        }
    }
}
