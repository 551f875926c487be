//! One mission from Python: [`Env`], the single-agent task (one action for the team), and
//! [`TeamEnv`], the multi-agent view (one state, action and reward per defender). Both keep
//! the mission's step records when asked, for the trajectory figure of `render()`.

use std::sync::{Mutex, OnceLock};

use herding::world::StepRecord;
use herding_policy::action_map::ACTION_COMPONENTS;
use herding_policy::environment::Environment;
use herding_policy::herding_env::{HerdingEnv, HerdingStepInfo};
use herding_policy::state_encoding::STATE_FEATURES;
use herding_tools::figures::trajectory::TrajectoryFigure;
use herding_tools::figures::{register_font, rgb_pixels};
use numpy::{PyArray1, PyArray2, PyArray3, PyArrayMethods, PyReadonlyArray1, PyReadonlyArray2, PyUntypedArrayMethods};
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::options::{EnvOptions, lock};

/// (defenders `[N, 2]`, attackers `[M, 2]`), m.
type Positions<'py> = (Bound<'py, PyArray2<f64>>, Bound<'py, PyArray2<f64>>);
/// (s', r, terminated, truncated, info) of the single-agent step.
type SingleStep<'py> = (Bound<'py, PyArray1<f32>>, f64, bool, bool, Bound<'py, PyDict>);
/// (s' `[N, 12]`, r `[N]`, terminated, truncated, info) of the multi-agent step.
type TeamStep<'py> = (Bound<'py, PyArray2<f32>>, Bound<'py, PyArray1<f64>>, bool, bool, Bound<'py, PyDict>);

/// A mission and, when kept, its step records.
pub(crate) struct Mission {
    env: HerdingEnv,
    records: Vec<StepRecord>,
    keep_records: bool,
    seed: Option<u64>,
}

impl Mission {
    fn new(options: &EnvOptions, keep_records: bool) -> PyResult<Self> {
        Ok(Self { env: options.build()?, records: Vec::new(), keep_records, seed: None })
    }

    fn reset(&mut self, seed: u64) -> Vec<f32> {
        self.records.clear();
        self.seed = Some(seed);
        self.env.reset(seed)
    }

    fn started(&self) -> PyResult<()> {
        match self.env.world() {
            Some(_) => Ok(()),
            None => Err(PyRuntimeError::new_err("call reset() before step()")),
        }
    }

    /// Keeps the latest step's record, when records are kept.
    fn keep_last(&mut self) {
        if self.keep_records
            && let Some(record) = self.env.world().and_then(|w| w.last.clone())
        {
            self.records.push(record);
        }
    }

    /// The trajectory figure of the mission so far as an RGB image `[height, width, 3]`.
    fn render<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray3<u8>>> {
        let (Some(world), Some(start)) = (self.env.world(), self.env.initial_state()) else {
            return Err(PyRuntimeError::new_err("call reset() before render()"));
        };
        static FONT: OnceLock<Result<(), String>> = OnceLock::new();
        FONT.get_or_init(|| register_font().map_err(|e| e.to_string())).clone().map_err(PyRuntimeError::new_err)?;
        let scenario = self.env.scenario();
        let dt = scenario.model.dt;
        let title = format!(
            "{} ({} + {}, seed {}): step {}{}",
            scenario.name,
            scenario.defender_count,
            scenario.attacker_count,
            self.seed.unwrap_or(0),
            world.step,
            world.outcome.map(|o| format!(", {}", o.name())).unwrap_or_default()
        );
        let figure = TrajectoryFigure::of(
            title,
            world.context.protected,
            start,
            &self.records,
            dt,
            scenario.model.effective_barrier(),
        );
        let (width, height, pixels) = rgb_pixels(&figure).map_err(|e| PyRuntimeError::new_err(format!("{e:#}")))?;
        PyArray1::from_vec(py, pixels).reshape([height as usize, width as usize, 3])
    }

    /// (defenders `[N, 2]`, attackers `[M, 2]`): the true positions now, m.
    fn positions<'py>(&self, py: Python<'py>) -> PyResult<Positions<'py>> {
        let world = self.env.world().ok_or_else(|| PyRuntimeError::new_err("call reset() first"))?;
        let table = |robots: &[herding::dynamics::Robot]| {
            let flat: Vec<f64> = robots.iter().flat_map(|r| [r.position.x, r.position.y]).collect();
            PyArray1::from_vec(py, flat).reshape([robots.len(), 2])
        };
        Ok((table(&world.defenders)?, table(&world.attackers)?))
    }
}

/// The facts of a step as the `info` dictionary of Gymnasium.
fn info_dict<'py>(py: Python<'py>, info: &HerdingStepInfo) -> PyResult<Bound<'py, PyDict>> {
    let dict = PyDict::new(py);
    dict.set_item("step", info.step)?;
    dict.set_item("outcome", info.outcome.map(|o| o.name()))?;
    dict.set_item("surrounded", info.surrounded())?;
    dict.set_item("start", info.start.name())?;
    dict.set_item("hidden_drawn", info.hidden_drawn)?;
    let terms = PyDict::new(py);
    let t = &info.terms;
    for (name, value) in [
        ("surround", t.surround),
        ("distance", t.distance),
        ("position", t.position),
        ("alignment", t.alignment),
        ("shaping", t.shaping),
        ("terminal", t.terminal),
    ] {
        terms.set_item(name, value)?;
    }
    dict.set_item("reward_terms", terms)?;
    Ok(dict)
}

/// A fixed-length slice of an array's values, or a `ValueError` naming what was expected.
fn values_of<const LEN: usize>(values: &[f32], what: &str) -> PyResult<[f32; LEN]> {
    let array: [f32; LEN] = values
        .try_into()
        .map_err(|_| PyValueError::new_err(format!("{what} must hold {LEN} values, got {}", values.len())))?;
    if array.iter().any(|v| v.is_nan()) {
        return Err(PyValueError::new_err(format!("{what} holds NaN")));
    }
    Ok(array)
}

/// One mission as a single-agent task: the state of SPEC.md §8 (defender 0's), one
/// normalised action for the team, the reward of SPEC.md §7.
#[pyclass(module = "herding._native")]
pub struct Env {
    // Boxed: a World holds over-aligned (64-byte) values, which a Python object cannot.
    mission: Mutex<Box<Mission>>,
}

#[pymethods]
impl Env {
    /// One mission of `settings` (see `EnvOptions`), keeping its step records for `render`
    /// when `keep_records`.
    #[new]
    fn new(settings: EnvOptions, keep_records: bool) -> PyResult<Self> {
        Ok(Self { mission: Mutex::new(Box::new(Mission::new(&settings, keep_records)?)) })
    }

    /// Starts the mission of `seed`; returns s_0 (`float32 [12]`).
    fn reset<'py>(&self, py: Python<'py>, seed: u64) -> PyResult<Bound<'py, PyArray1<f32>>> {
        let state = lock(&self.mission)?.reset(seed);
        Ok(PyArray1::from_vec(py, state))
    }

    /// Applies a normalised action (`float32 [5]`, clipped and projected here); returns
    /// (s', r, terminated, truncated, info).
    fn step<'py>(&self, py: Python<'py>, action: PyReadonlyArray1<'py, f32>) -> PyResult<SingleStep<'py>> {
        let mut action: [f32; ACTION_COMPONENTS] = values_of(action.as_slice()?, "the action")?;
        let mut mission = lock(&self.mission)?;
        mission.started()?;
        mission.env.project_action(&mut action);
        let outcome = mission.env.step(&action);
        mission.keep_last();
        let info = info_dict(py, &outcome.info)?;
        Ok((PyArray1::from_vec(py, outcome.state), outcome.reward, outcome.terminal, outcome.truncated, info))
    }

    /// The trajectory figure so far, RGB `uint8 [height, width, 3]` (needs `keep_records`).
    fn render<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray3<u8>>> {
        lock(&self.mission)?.render(py)
    }

    /// The true positions now: (defenders `[N, 2]`, attackers `[M, 2]`), m.
    fn positions<'py>(&self, py: Python<'py>) -> PyResult<Positions<'py>> {
        lock(&self.mission)?.positions(py)
    }

    /// (defenders, attackers) of the scenario.
    #[getter]
    fn team_sizes(&self) -> PyResult<(usize, usize)> {
        let mission = lock(&self.mission)?;
        let scenario = mission.env.scenario();
        Ok((scenario.defender_count, scenario.attacker_count))
    }

    /// The step, s.
    #[getter]
    fn dt(&self) -> PyResult<f64> {
        Ok(lock(&self.mission)?.env.scenario().model.dt)
    }
}

/// One mission with one agent per defender: each defender i sees its own state s_i (its
/// own estimate θ_i, after negotiation), executes its own action and is scored with θ_i.
#[pyclass(module = "herding._native")]
pub struct TeamEnv {
    mission: Mutex<Box<Mission>>,
}

#[pymethods]
impl TeamEnv {
    /// One mission of `settings` (its `team` must be "same": every defender is an agent).
    #[new]
    fn new(settings: EnvOptions, keep_records: bool) -> PyResult<Self> {
        if settings.team != "same" {
            return Err(PyValueError::new_err(
                "a team environment makes every defender an agent: team must be \"same\"",
            ));
        }
        Ok(Self { mission: Mutex::new(Box::new(Mission::new(&settings, keep_records)?)) })
    }

    /// Starts the mission of `seed`; returns every defender's s_0 (`float32 [N, 12]`).
    fn reset<'py>(&self, py: Python<'py>, seed: u64) -> PyResult<Bound<'py, PyArray2<f32>>> {
        let mut mission = lock(&self.mission)?;
        mission.reset(seed);
        states_array(py, &mission.env.defender_states())
    }

    /// Applies one normalised action per defender (`float32 [N, 5]`); returns
    /// (s' `[N, 12]`, r `[N]`, terminated, truncated, info).
    fn step<'py>(&self, py: Python<'py>, actions: PyReadonlyArray2<'py, f32>) -> PyResult<TeamStep<'py>> {
        let mut mission = lock(&self.mission)?;
        mission.started()?;
        let n = mission.env.scenario().defender_count;
        let shape = actions.shape().to_vec();
        if shape != [n, ACTION_COMPONENTS] {
            return Err(PyValueError::new_err(format!("actions must be [{n}, {ACTION_COMPONENTS}], got {shape:?}")));
        }
        let values = actions.as_slice()?;
        let joint: Vec<[f32; ACTION_COMPONENTS]> = values
            .chunks_exact(ACTION_COMPONENTS)
            .enumerate()
            .map(|(i, row)| values_of(row, &format!("the action of defender {i}")))
            .collect::<PyResult<_>>()?;
        let outcome = mission.env.step_defenders(&joint);
        mission.keep_last();
        let info = info_dict(py, &outcome.info)?;
        let states = states_array(py, &outcome.states)?;
        Ok((states, PyArray1::from_vec(py, outcome.rewards), outcome.terminal, outcome.truncated, info))
    }

    /// The trajectory figure so far, RGB `uint8 [height, width, 3]` (needs `keep_records`).
    fn render<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray3<u8>>> {
        lock(&self.mission)?.render(py)
    }

    /// The number of defenders (agents).
    #[getter]
    fn num_agents(&self) -> PyResult<usize> {
        Ok(lock(&self.mission)?.env.scenario().defender_count)
    }
}

/// Per-defender states as `float32 [N, 12]`.
fn states_array<'py>(py: Python<'py>, states: &[[f32; STATE_FEATURES]]) -> PyResult<Bound<'py, PyArray2<f32>>> {
    PyArray1::from_vec(py, states.concat()).reshape([states.len(), STATE_FEATURES])
}
