//! The largest sizes the Python API accepts (docs/design.md §9), checked before anything of
//! that size is allocated: an `InvalidParameterError` naming the parameter, its value and the
//! limit, instead of an allocation that aborts the interpreter. Exposed as
//! `ibsr._core.LIMITS`, which the command line checks its options against.

use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::convert::{Int, bounded_count};
use crate::errors::{Kind, new_err};

/// Runs per `run_experiment` call (every record is kept until the call returns).
pub const MAX_RUNS: usize = 1 << 20;
/// Episodes per run or evaluation.
pub const MAX_EPISODES: usize = 1 << 20;
/// Steps per episode.
pub const MAX_STEPS: usize = 1 << 24;
/// Steps a run records in all (`episodes * steps`): 16 bytes each (reward and running
/// mean), so a run's records stay below 2 GiB.
pub const MAX_STEPS_PER_RUN: usize = 1 << 27;

/// `(episodes, steps)` of a run, each within its limit, steps at least 1, and their product
/// within [`MAX_STEPS_PER_RUN`].
pub fn run_shape(episodes: &Int, steps: &Int) -> PyResult<(usize, usize)> {
    let episodes = bounded_count("episodes", episodes, MAX_EPISODES)?;
    let steps = bounded_count("steps", steps, MAX_STEPS)?;
    if steps == 0 {
        return Err(new_err(
            Kind::InvalidParameter,
            "invalid parameter `steps` = 0: must be >= 1",
        ));
    }
    if episodes * steps > MAX_STEPS_PER_RUN {
        return Err(new_err(
            Kind::InvalidParameter,
            format!(
                "invalid parameters `episodes` x `steps` = {episodes} x {steps}: a run records \
                 at most {MAX_STEPS_PER_RUN} steps"
            ),
        ));
    }
    Ok((episodes, steps))
}

/// Adds `LIMITS` (name -> limit) to the module.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let limits = PyDict::new(m.py());
    limits.set_item("runs", MAX_RUNS)?;
    limits.set_item("episodes", MAX_EPISODES)?;
    limits.set_item("steps", MAX_STEPS)?;
    limits.set_item("steps_per_run", MAX_STEPS_PER_RUN)?;
    limits.set_item("threads", ibsr_core::train::MAX_THREADS)?;
    m.add("LIMITS", limits)
}
