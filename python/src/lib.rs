//! `herding._native`: the Rust half of the Python package. Each class is a thin binding of
//! a `herding-policy` type; the Gymnasium and PettingZoo classes of `python/herding/` wrap
//! them (spaces, `render`, dictionaries of agents).
//!
//! - `environment::Env`: one mission as a single-agent task (`herding_policy::herding_env::HerdingEnv`);
//! - `environment::TeamEnv`: one mission, one agent per defender (the multi-agent view);
//! - `vector::VecEnv`: many missions stepped in Rust across threads, auto-reset;
//! - `policy::Policy`: a trained actor, the shipped one or a checkpoint, and the
//!   exchange of its weights with other frameworks.
//!
//! Every array crosses as numpy: states `float32 [.., 12]`, actions `float32 [.., 5]`
//! normalised to [-1, 1], rewards `float64`. Bad input raises `ValueError` (or
//! `FileNotFoundError` for a missing checkpoint) with the reason, never a panic.

mod environment;
mod options;
mod policy;
mod vector;

use pyo3::prelude::*;

/// The extension module.
#[pymodule]
fn _native(module: &Bound<'_, PyModule>) -> PyResult<()> {
    module.add_class::<environment::Env>()?;
    module.add_class::<environment::TeamEnv>()?;
    module.add_class::<vector::VecEnv>()?;
    module.add_class::<policy::Policy>()?;
    module.add_function(wrap_pyfunction!(options::scenario_names, module)?)?;
    module.add_function(wrap_pyfunction!(options::scenario_text, module)?)?;
    module.add_function(wrap_pyfunction!(policy::save_policy, module)?)?;
    module.add("STATE_DIM", herding_policy::state_encoding::STATE_FEATURES)?;
    module.add("ACTION_DIM", herding_policy::action_map::ACTION_COMPONENTS)?;
    Ok(())
}
