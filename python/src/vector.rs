//! Many missions stepped in Rust across threads, with the interpreter released while they
//! run ([`VectorHerdingEnv`]): numpy arrays in and out, no Python work per environment.

use std::sync::Mutex;

use herding_policy::action_map::ACTION_COMPONENTS;
use herding_policy::state_encoding::STATE_FEATURES;
use herding_policy::vector_env::VectorHerdingEnv;
use numpy::{PyArray1, PyArray2, PyArrayMethods, PyReadonlyArray2, PyUntypedArrayMethods};
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;

use crate::options::{EnvOptions, lock};

/// `num_envs` missions with automatic reset (see `herding_policy::vector_env`).
#[pyclass(module = "herding._native")]
pub struct VecEnv {
    // Boxed: the environments hold over-aligned values, which a Python object cannot.
    inner: Mutex<Box<VectorHerdingEnv>>,
    num_envs: usize,
    started: Mutex<bool>,
}

/// The arrays of one step: states, final states, rewards, terminated, truncated,
/// surrounded, episode steps.
type StepArrays<'py> = (
    Bound<'py, PyArray2<f32>>,
    Bound<'py, PyArray2<f32>>,
    Bound<'py, PyArray1<f64>>,
    Bound<'py, PyArray1<bool>>,
    Bound<'py, PyArray1<bool>>,
    Bound<'py, PyArray1<bool>>,
    Bound<'py, PyArray1<u32>>,
);

#[pymethods]
impl VecEnv {
    /// `num_envs` missions of `settings` (see `EnvOptions`) on `threads` threads (0: one per core).
    #[new]
    fn new(num_envs: usize, threads: usize, settings: EnvOptions) -> PyResult<Self> {
        let envs = (0..num_envs).map(|_| settings.build()).collect::<PyResult<Vec<_>>>()?;
        let inner = VectorHerdingEnv::new(envs, threads).map_err(|e| PyValueError::new_err(e.to_string()))?;
        Ok(Self { inner: Mutex::new(Box::new(inner)), num_envs, started: Mutex::new(false) })
    }

    /// How many environments.
    #[getter]
    fn num_envs(&self) -> usize {
        self.num_envs
    }

    /// How many threads step them.
    #[getter]
    fn threads(&self) -> PyResult<usize> {
        Ok(lock(&self.inner)?.threads())
    }

    /// Starts environment k on the mission of seed + k; returns the states `float32 [num_envs, 12]`.
    fn reset<'py>(&self, py: Python<'py>, seed: u64) -> PyResult<Bound<'py, PyArray2<f32>>> {
        let mut guard = lock(&self.inner)?;
        let inner: &mut VectorHerdingEnv = &mut guard;
        let states = py.detach(|| inner.reset(seed));
        *lock(&self.started)? = true;
        PyArray1::from_vec(py, states).reshape([self.num_envs, STATE_FEATURES])
    }

    /// Steps every environment with its row of `actions` (`float32 [num_envs, 5]`); returns
    /// (states, final states, rewards, terminated, truncated, surrounded, episode steps).
    /// Where an episode ended, `states` holds the next episode's s_0 and `final_states` its last s'.
    fn step<'py>(&self, py: Python<'py>, actions: PyReadonlyArray2<'py, f32>) -> PyResult<StepArrays<'py>> {
        if !*lock(&self.started)? {
            return Err(PyRuntimeError::new_err("call reset() before step()"));
        }
        let shape = actions.shape().to_vec();
        if shape != [self.num_envs, ACTION_COMPONENTS] {
            return Err(PyValueError::new_err(format!(
                "actions must be [{}, {ACTION_COMPONENTS}], got {shape:?}",
                self.num_envs
            )));
        }
        let values = actions.as_slice()?.to_vec();
        if values.iter().any(|v| v.is_nan()) {
            return Err(PyValueError::new_err("the actions hold NaN"));
        }
        let mut guard = lock(&self.inner)?;
        let inner: &mut VectorHerdingEnv = &mut guard;
        let step = py.detach(|| inner.step(&values)).map_err(|e| PyValueError::new_err(e.to_string()))?;
        let n = self.num_envs;
        Ok((
            PyArray1::from_vec(py, step.states).reshape([n, STATE_FEATURES])?,
            PyArray1::from_vec(py, step.final_states).reshape([n, STATE_FEATURES])?,
            PyArray1::from_vec(py, step.rewards),
            PyArray1::from_vec(py, step.terminal),
            PyArray1::from_vec(py, step.truncated),
            PyArray1::from_vec(py, step.surrounded),
            PyArray1::from_vec(py, step.episode_steps),
        ))
    }
}
