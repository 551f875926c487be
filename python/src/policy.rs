//! A trained actor from Python, and the way back: [`Policy`] loads the shipped policy or a
//! checkpoint folder and acts on a batch of states; [`save_policy`] writes weights trained
//! elsewhere (torch, JAX) as a checkpoint folder that `herd --model` and `Policy.load` read.
//!
//! The exchanged numbers are three dense layers, input first, each `(W [d_in, d_out], b
//! [d_out])` with y = x W + b: ReLU after the first two, tanh after the last (SPEC.md §8).

use std::path::PathBuf;
use std::sync::Mutex;

use herding::scenario::Scenario;
use herding_policy::action_map::ActionMap;
use herding_policy::checkpoint::{CHECKPOINT_FORMAT_VERSION, CheckpointMetadata, load_model, save_checkpoint};
use herding_policy::inference::ActorInference;
use herding_policy::learner::Algorithm;
use herding_policy::network::{Actor, ComputeBackend, LayerValues};
use herding_policy::state_encoding::StateEncoder;
use numpy::{PyArray1, PyArray2, PyArrayMethods, PyReadonlyArray1, PyReadonlyArray2, PyUntypedArrayMethods};
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;

use crate::options::{checkpoint_error, parse_reward};

/// One layer as numpy: (W `[d_in, d_out]`, b `[d_out]`).
type LayerArrays<'py> = (Bound<'py, PyArray2<f32>>, Bound<'py, PyArray1<f32>>);

/// A trained actor π(s) with the metadata of its checkpoint.
#[pyclass(module = "herding._native")]
pub struct Policy {
    // Boxed: burn's values may be over-aligned, which a Python object cannot be.
    actor: Mutex<Box<ActorInference>>,
    metadata: CheckpointMetadata,
    source: String,
}

#[pymethods]
impl Policy {
    /// The checkpoint folder `path` (the shipped policy, embedded, when None).
    #[staticmethod]
    #[pyo3(signature = (path = None))]
    fn load(path: Option<PathBuf>) -> PyResult<Self> {
        let checkpoint = load_model(path.as_deref(), ComputeBackend::default()).map_err(checkpoint_error)?;
        Ok(Self {
            actor: Mutex::new(Box::new(ActorInference::from_actor(&checkpoint.actor))),
            source: checkpoint.dir.display().to_string(),
            metadata: checkpoint.metadata,
        })
    }

    /// π(s) for states `float32 [B, 12]` (normalised, SPEC.md §8): actions `float32 [B, 5]`
    /// in [-1, 1], scaled to the action bounds by the environments.
    fn act<'py>(&self, py: Python<'py>, states: PyReadonlyArray2<'py, f32>) -> PyResult<Bound<'py, PyArray2<f32>>> {
        let dim = self.metadata.network.state_dim;
        let shape = states.shape().to_vec();
        if shape.len() != 2 || shape[1] != dim {
            return Err(PyValueError::new_err(format!("states must be [batch, {dim}], got {shape:?}")));
        }
        let values = states.as_slice()?.to_vec();
        if values.iter().any(|v| !v.is_finite()) {
            return Err(PyValueError::new_err("the states hold a value that is not finite"));
        }
        let mut guard = self.actor.lock().map_err(|_| PyRuntimeError::new_err("the policy was poisoned"))?;
        let actor: &mut ActorInference = &mut guard;
        let actions = py.detach(|| actor.act_batch(&values));
        PyArray1::from_vec(py, actions).reshape([shape[0], self.metadata.network.action_dim])
    }

    /// The checkpoint's metadata as JSON (bounds, team size, reward, seed, command).
    fn metadata_json(&self) -> PyResult<String> {
        serde_json::to_string_pretty(&self.metadata).map_err(|e| PyRuntimeError::new_err(e.to_string()))
    }

    /// Where it was loaded from.
    #[getter]
    fn source(&self) -> &str {
        &self.source
    }

    /// The three layers, input first: `[(W float32 [d_in, d_out], b float32 [d_out]), ...]`.
    fn weights<'py>(&self, py: Python<'py>) -> PyResult<Vec<LayerArrays<'py>>> {
        let actor = self.actor.lock().map_err(|_| PyRuntimeError::new_err("the policy was poisoned"))?;
        actor
            .actor()
            .layer_values()
            .into_iter()
            .map(|layer| {
                let weight = PyArray1::from_vec(py, layer.weight).reshape([layer.d_in, layer.d_out])?;
                Ok((weight, PyArray1::from_vec(py, layer.bias)))
            })
            .collect()
    }
}

/// Writes three layers (input first, each `(W [d_in, d_out], b [d_out])`, float32) as a
/// checkpoint folder with its metadata; returns the folder. The state bounds and action
/// scale are those of SPEC.md §8 and the train scenario, the ones every environment uses.
#[pyfunction]
#[pyo3(signature = (folder, weights, *, team_size = 8, reward = "state-dependent".to_string(), seed = 0,
    algorithm = "td3".to_string(), episodes = 0, command_line = String::new(), notes = String::new(),
    velocity_observation = true))]
#[allow(clippy::too_many_arguments)]
pub fn save_policy(
    folder: PathBuf,
    weights: Vec<(PyReadonlyArray2<'_, f32>, PyReadonlyArray1<'_, f32>)>,
    team_size: usize,
    reward: String,
    seed: u64,
    algorithm: String,
    episodes: usize,
    command_line: String,
    notes: String,
    velocity_observation: bool,
) -> PyResult<PathBuf> {
    let layers: Vec<LayerValues> = weights
        .iter()
        .enumerate()
        .map(|(k, (weight, bias))| {
            let shape = weight.shape().to_vec();
            if shape.len() != 2 {
                return Err(PyValueError::new_err(format!("layer {k}: W must be 2-D [d_in, d_out], got {shape:?}")));
            }
            Ok(LayerValues {
                d_in: shape[0],
                d_out: shape[1],
                weight: weight.as_slice()?.to_vec(),
                bias: bias.as_slice()?.to_vec(),
            })
        })
        .collect::<PyResult<_>>()?;
    let layers: [LayerValues; 3] = layers.try_into().map_err(|given: Vec<LayerValues>| {
        PyValueError::new_err(format!("weights must hold 3 layers, got {}", given.len()))
    })?;
    let actor =
        Actor::from_layer_values(&layers, &ComputeBackend::default().device()).map_err(PyValueError::new_err)?;
    let algorithm = match algorithm.as_str() {
        "ddpg" => Algorithm::Ddpg,
        "td3" => Algorithm::Td3,
        other => return Err(PyValueError::new_err(format!("algorithm {other:?} is not \"ddpg\" or \"td3\""))),
    };
    let train = Scenario::builtin("train").map_err(|e| PyRuntimeError::new_err(e.to_string()))?;
    let encoder = StateEncoder { velocity_observation, ..StateEncoder::default() };
    let metadata = CheckpointMetadata {
        format_version: CHECKPOINT_FORMAT_VERSION,
        network: actor.shape(),
        state_bounds: encoder.bounds.features.to_vec(),
        action_scale: ActionMap::new(train.model.action_bounds).bounds.scale().to_vec(),
        team_size,
        reward_variant: parse_reward(&reward)?,
        algorithm,
        seed,
        command_line,
        git_revision: "python".into(),
        episodes,
        velocity_observation,
        notes,
    };
    save_checkpoint(&folder, &metadata, &actor, None).map_err(checkpoint_error)?;
    Ok(folder)
}
