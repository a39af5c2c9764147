//! `ibsr._core.run_experiment`: many independent seeded runs of one (scene, task, agent), in
//! parallel in Rust with the GIL released.

use std::sync::Mutex;

use ibsr_core::train::run_range_with_progress;
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::agent::{build_config, train_config};
use crate::convert::count;
use crate::errors::build_err;
use crate::errors::{IntoPyResult, detach_guarded};
use crate::py_task::task_spec;
use crate::record::record_to_dict;
use crate::scene::scene_from_py;

/// Runs ``n_runs`` independent runs of ``agent`` (a preset name, with ``agent_params``
/// overrides) on ``task`` (see ``Task.kinds()``, with ``task_params`` overrides) in ``scene``
/// (a built-in name, a TOML path or a Scene), on ``threads`` threads (None: every core), with
/// the GIL released. Run i uses seeds derived from (``seed``, i) only, so the results are
/// identical whatever ``threads`` is, and any run can be repeated alone: ``first_run = k``
/// runs runs k..k + ``n_runs`` of the batch (a chunk of a longer study), each with its own
/// seeds.
///
/// Each run has ``episodes`` episodes of ``steps`` steps (``goal_mode`` ``"latch"``,
/// ``"restart"`` or ``"continue"``; the latch closes after more than ``latch_steps``
/// consecutive steps at the goal: 5 is the reference framework's, 0 the first arrival). ``progress(finished)`` is called (holding the GIL
/// briefly) each time a run finishes; an exception it raises is re-raised after the runs.
///
/// Returns one dict per run, in run order: ``rewards`` and ``average_reward`` (episodes,
/// steps) float64 (the running mean of reward from step 0 of each episode);
/// ``reached_goal`` (episodes,) bool; ``first_goal_step`` (episodes,) int64, -1 for never;
/// ``collisions``, ``traps``, ``goal_steps``, ``learning_steps`` (episodes,) int64;
/// ``path_length``, ``total_reward``, ``final_average_reward`` (episodes,) float64;
/// ``trajectory`` (episodes, steps + 1, 2) float64 if ``record_trajectory`` (positions in
/// metres; a latched episode repeats its last position); ``cpu_learner_s``, ``cpu_env_s``,
/// ``cpu_total_s`` (float seconds of CPU time of the run's thread, totals of the run) and
/// ``wall_learner_s``, ``wall_env_s``, ``wall_total_s`` (the same in wall-clock time);
/// ``steps`` (int, simulated steps);
/// ``seed`` (int); ``agent`` (str).
#[pyfunction]
#[pyo3(signature = (
    scene, task, agent, agent_params = None, *, n_runs, seed, episodes = 6, steps = 3600,
    goal_mode = "latch", task_params = None, threads = None, record_trajectory = true,
    progress = None, first_run = 0, latch_steps = 5
))]
#[allow(clippy::too_many_arguments)]
pub fn run_experiment<'py>(
    py: Python<'py>,
    scene: &Bound<'py, PyAny>,
    task: &str,
    agent: &Bound<'py, PyAny>,
    agent_params: Option<&Bound<'py, PyDict>>,
    n_runs: i64,
    seed: u64,
    episodes: i64,
    steps: i64,
    goal_mode: &str,
    task_params: Option<&Bound<'py, PyDict>>,
    threads: Option<i64>,
    record_trajectory: bool,
    progress: Option<Py<PyAny>>,
    first_run: i64,
    latch_steps: i64,
) -> PyResult<Vec<Bound<'py, PyDict>>> {
    let n_runs = count("n_runs", n_runs)?;
    let first_run = count("first_run", first_run)?;
    // Both counts come from non-negative i64s: their sum fits a 64-bit usize.
    let runs = first_run..first_run + n_runs;
    let threads = threads
        .map(|t| count("threads", t))
        .transpose()?
        .unwrap_or(0);
    let agent_config = build_config(py, agent, agent_params)?;
    let config = train_config(
        episodes,
        steps,
        goal_mode,
        latch_steps,
        record_trajectory,
        true,
    )?;
    let scene = scene_from_py(scene)?;
    let spec = task_spec(task, scene, task_params)?;
    spec.build().map_err(build_err)?; // check once, with the error's own Python type

    // The callback runs with no lock held: Python code may release the GIL at any time (I/O,
    // the interpreter's thread switch), and a worker waiting on a lock while holding the GIL
    // would then deadlock with it. The lock is only taken to read or store the first error.
    let callback_error: Mutex<Option<PyErr>> = Mutex::new(None);
    let first_error = || callback_error.lock().unwrap_or_else(|p| p.into_inner());
    let report = |finished: usize| {
        if let Some(callback) = &progress {
            Python::attach(|py| {
                if first_error().is_some() {
                    return; // the guard is dropped before the call below
                }
                if let Err(e) = callback.call1(py, (finished,)) {
                    first_error().get_or_insert(e);
                }
            });
        }
    };
    let records = detach_guarded(py, || {
        run_range_with_progress(
            runs,
            seed,
            threads,
            |_run| {
                spec.build()
                    .map_err(|e| ibsr_core::Error::env(e.to_string()))
            },
            &agent_config,
            &config,
            &report,
        )
    })?
    .py()?;
    if let Some(e) = callback_error
        .into_inner()
        .unwrap_or_else(|p| p.into_inner())
    {
        return Err(e);
    }
    records.iter().map(|r| record_to_dict(py, r)).collect()
}
