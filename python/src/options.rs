//! What every environment class is built from: the scenario with its overrides and the
//! settings of [`HerdingEnvConfig`], read from Python keyword arguments and checked.

use std::path::Path;

use herding::scenario::{InitKind, Scenario};
use herding_policy::checkpoint::{CheckpointError, load_model};
use herding_policy::herding_env::{HerdingEnv, HerdingEnvConfig, TeamRule};
use herding_policy::inference::ActorInference;
use herding_policy::network::ComputeBackend;
use herding_policy::reward::RewardVariant;
use pyo3::exceptions::{PyFileNotFoundError, PyRuntimeError, PyValueError};
use pyo3::prelude::*;

/// The settings shared by `Env`, `TeamEnv` and `VecEnv`: a dictionary with these keys, made
/// by `herding.scenario.native_settings` on the Python side.
#[derive(Clone, Debug, FromPyObject)]
#[pyo3(from_item_all)]
pub struct EnvOptions {
    /// A builtin scenario name or a TOML file.
    pub scenario: String,
    /// `key.path=value` overrides, as `herd --set`.
    pub overrides: Vec<String>,
    /// "state-dependent" (default), "static" or "distance-kept".
    pub reward: String,
    /// "front", "behind", "mixed", or None for the scenario's.
    pub init: Option<String>,
    /// "same" (every defender executes the action), "shipped" (the shipped actor plus the
    /// agent's deviation, as `herd train`) or a checkpoint folder used the same way.
    pub team: String,
    /// Steps after which an episode is truncated.
    pub step_cap: u32,
    /// Episodes with the fixed attacker set before they are drawn (0: always drawn).
    pub fixed_hidden_episodes: usize,
}

impl EnvOptions {
    /// One environment built from these options.
    pub fn build(&self) -> PyResult<HerdingEnv> {
        let scenario = Scenario::resolve_with(&self.scenario, &self.overrides)
            .map_err(|e| PyValueError::new_err(format!("scenario {:?}: {e}", self.scenario)))?;
        let reward = parse_reward(&self.reward)?;
        let init = self.init.as_deref().map(parse_init).transpose()?;
        if self.step_cap == 0 {
            return Err(PyValueError::new_err("step_cap must be at least 1"));
        }
        let (team, actor) = match self.team.as_str() {
            "same" => (TeamRule::SameAction, None),
            "shipped" => (TeamRule::PolicyOffset, Some(load_actor(None)?)),
            folder => (TeamRule::PolicyOffset, Some(load_actor(Some(Path::new(folder)))?)),
        };
        let config = HerdingEnvConfig {
            init,
            reward,
            fixed_hidden_episodes: self.fixed_hidden_episodes,
            step_cap: self.step_cap,
            team,
            ..HerdingEnvConfig::default()
        };
        let mut env = HerdingEnv::new(scenario, config);
        if let Some(actor) = actor {
            env.set_team_actor(actor);
        }
        Ok(env)
    }
}

/// The reward variant by its command-line name.
pub fn parse_reward(name: &str) -> PyResult<RewardVariant> {
    [RewardVariant::StateDependent, RewardVariant::StaticWeight, RewardVariant::DistanceKept]
        .into_iter()
        .find(|v| v.name() == name)
        .ok_or_else(|| {
            PyValueError::new_err(format!(
                "reward {name:?} is not one of \"state-dependent\", \"static\", \"distance-kept\""
            ))
        })
}

/// The start kind by its name.
fn parse_init(name: &str) -> PyResult<InitKind> {
    [InitKind::Front, InitKind::Behind, InitKind::Mixed]
        .into_iter()
        .find(|k| k.name() == name)
        .ok_or_else(|| PyValueError::new_err(format!("init {name:?} is not one of \"front\", \"behind\", \"mixed\"")))
}

/// A checkpoint's actor (the shipped one for `None`), ready for inference.
pub fn load_actor(folder: Option<&Path>) -> PyResult<ActorInference> {
    let checkpoint = load_model(folder, ComputeBackend::default()).map_err(checkpoint_error)?;
    Ok(ActorInference::from_actor(&checkpoint.actor))
}

/// A checkpoint error as the Python exception a user expects.
pub fn checkpoint_error(error: CheckpointError) -> PyErr {
    match error {
        CheckpointError::Missing { .. } => PyFileNotFoundError::new_err(error.to_string()),
        other => PyValueError::new_err(other.to_string()),
    }
}

/// The environment behind `mutex`, or a `RuntimeError` if an earlier call panicked holding it.
pub fn lock<T>(mutex: &std::sync::Mutex<T>) -> PyResult<std::sync::MutexGuard<'_, T>> {
    mutex.lock().map_err(|_| PyRuntimeError::new_err("the environment was poisoned by an earlier failure"))
}

/// The names of the builtin scenarios.
#[pyfunction]
pub fn scenario_names() -> Vec<&'static str> {
    Scenario::builtin_names()
}

/// The TOML text of a builtin scenario.
#[pyfunction]
pub fn scenario_text(name: &str) -> PyResult<&'static str> {
    Scenario::builtin_text(name).ok_or_else(|| {
        PyValueError::new_err(format!("no builtin scenario {name:?}; one of {}", Scenario::builtin_names().join(", ")))
    })
}
