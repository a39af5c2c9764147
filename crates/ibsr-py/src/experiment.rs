//! `ibsr._core.run_experiment`: many independent seeded runs of one (scene, task, agent), in
//! parallel in Rust with the GIL released, and `CancelToken`, which stops them early.

/// How often the calling thread looks for a signal (Ctrl-C) while the runs go on.
const SIGNAL_POLL: Duration = Duration::from_millis(100);

/// A flag that stops the runs of the ``run_experiment`` calls it was passed to (as
/// ``cancel=``) at their next simulated step; the calls then raise ``CancelledError``. Set it
/// with ``cancel()`` from any thread, e.g. the main thread on ``KeyboardInterrupt`` while
/// worker threads run experiments. A token stays set.
#[pyclass(module = "ibsr._core", name = "CancelToken", frozen)]
#[derive(Default)]
pub struct PyCancelToken {
    flag: Arc<AtomicBool>,
}

#[pymethods]
impl PyCancelToken {
    /// A token that is not set.
    #[new]
    fn new() -> Self {
        Self::default()
    }

    /// Sets the token: every run of a call holding it stops at its next step.
    fn cancel(&self) {
        self.flag.store(true, Ordering::Relaxed);
    }

    /// Whether the token is set.
    #[getter]
    fn cancelled(&self) -> bool {
        self.flag.load(Ordering::Relaxed)
    }

    fn __repr__(&self) -> String {
        format!("CancelToken(cancelled={})", self.cancelled())
    }
}

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{RecvTimeoutError, channel};
use std::time::Duration;

use ibsr_core::train::{RangeOutcome, run_range_interruptible};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::agent::{build_config, train_config};
use crate::convert::{Flag, Int, Seed, Text, bounded_count, dict};
use crate::errors::{IntoPyResult, build_err, panic_err};
use crate::errors::{Kind, new_err};
use crate::limits::MAX_RUNS;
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
/// consecutive steps at the goal: 5 is the reference framework's, 0 the first arrival);
/// ``n_runs`` is at most 2^20. ``progress(finished)`` is called on the calling thread each
/// time a run finishes; an exception it raises is re-raised after the runs (a
/// ``KeyboardInterrupt`` or ``SystemExit`` stops them first, as Ctrl-C does). Ctrl-C (a signal
/// seen within 0.1 s on the main thread) stops the runs at their next step and raises
/// ``KeyboardInterrupt``; setting ``cancel`` (a ``CancelToken``) stops them likewise and
/// raises ``CancelledError``. Either way the runs that had finished are not returned but
/// kept on the exception, as its ``finished_runs`` attribute: a list of ``(run index,
/// record)`` in run order (the records ``run_experiment`` would have returned for those
/// runs), so that a study keeps them; ``progress`` counts finished runs only.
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
    scene, task, agent, agent_params = None, *, n_runs, seed, episodes = Int::Value(6), steps = Int::Value(3600),
    goal_mode = Text::of("latch"), task_params = None, threads = None, record_trajectory = Flag::of(true),
    progress = None, first_run = Int::Value(0), latch_steps = Int::Value(5), cancel = None
),
text_signature = "(scene, task, agent, agent_params=None, *, n_runs, seed, episodes=6, steps=3600, goal_mode='latch', task_params=None, threads=None, record_trajectory=True, progress=None, first_run=0, latch_steps=5, cancel=None)"
)]
#[allow(clippy::too_many_arguments)]
pub fn run_experiment<'py>(
    py: Python<'py>,
    scene: &Bound<'py, PyAny>,
    task: Text,
    agent: &Bound<'py, PyAny>,
    agent_params: Option<&Bound<'py, PyAny>>,
    n_runs: Int,
    seed: Seed,
    episodes: Int,
    steps: Int,
    goal_mode: Text,
    task_params: Option<&Bound<'py, PyAny>>,
    threads: Option<Int>,
    record_trajectory: Flag,
    progress: Option<Bound<'py, PyAny>>,
    first_run: Int,
    latch_steps: Int,
    cancel: Option<&Bound<'py, PyAny>>,
) -> PyResult<Vec<Bound<'py, PyDict>>> {
    let task = task.get("task")?;
    let (agent_params, task_params) = (
        dict("agent_params", agent_params)?,
        dict("task_params", task_params)?,
    );
    // None (the default, and an explicit None) is no callback / no token.
    let progress = match progress.filter(|p| !p.is_none()) {
        Some(p) if !p.is_callable() => {
            return Err(new_err(
                Kind::InvalidType,
                format!(
                    "invalid parameter `progress`: expected a callable or None, got {}",
                    crate::convert::type_name(&p)
                ),
            ));
        }
        p => p.map(Bound::unbind),
    };
    let cancel = match cancel.filter(|c| !c.is_none()) {
        None => None,
        Some(c) => Some(c.cast::<PyCancelToken>().map_err(|_| {
            new_err(
                Kind::InvalidType,
                format!(
                    "invalid parameter `cancel`: expected a CancelToken or None, got {}",
                    crate::convert::type_name(c)
                ),
            )
        })?),
    };
    let n_runs = bounded_count("n_runs", &n_runs, MAX_RUNS)?;
    // Below 2^63 - MAX_RUNS, `first_run + n_runs` cannot overflow (and fits the u64 a run's
    // index becomes in its seeds).
    let first_run = bounded_count("first_run", &first_run, (1 << 63) - MAX_RUNS)?;
    let runs = first_run..first_run + n_runs;
    let threads = threads
        .map(|t| bounded_count("threads", &t, ibsr_core::train::MAX_THREADS))
        .transpose()?
        .unwrap_or(0);
    let agent_config = build_config(py, agent, agent_params)?;
    let config = train_config(
        &episodes,
        &steps,
        &goal_mode.get("goal_mode")?,
        &latch_steps,
        record_trajectory.get("record_trajectory")?,
        true,
    )?;
    let scene = scene_from_py(scene)?;
    let spec = task_spec(&task, scene, task_params)?;
    spec.build().map_err(build_err)?; // check once, with the error's own Python type
    let flag = cancel.map_or_else(Arc::default, |c| c.get().flag.clone());

    // The runs go on a thread of their own; this thread (which holds the callback) waits for
    // their progress events and, at least every SIGNAL_POLL, takes the GIL to call the
    // callback and to look for a signal: Ctrl-C sets the flag, the runs stop at their next
    // step, and the KeyboardInterrupt is raised here (docs/design.md §9). Nothing holds a lock
    // while Python code runs.
    let (events, finished) = channel::<usize>();
    let (spec, agent_config, config, cancel_flag) = (&spec, &agent_config, &config, &*flag);
    let (outcome, interrupt, callback_error) = py.detach(move || {
        std::thread::scope(|scope| {
            let worker = scope.spawn(move || {
                let events = events; // dropped when the runs end: that ends the loop below
                std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
                    run_range_interruptible(
                        runs,
                        seed.0,
                        threads,
                        |_run| {
                            spec.build()
                                .map_err(|e| ibsr_core::Error::env(e.to_string()))
                        },
                        agent_config,
                        config,
                        &|n| {
                            // The receiver outlives the runs: a send cannot fail.
                            let _ = events.send(n);
                        },
                        cancel_flag,
                    )
                }))
            });
            let mut interrupt: Option<PyErr> = None;
            let mut callback_error: Option<PyErr> = None;
            loop {
                let event = match finished.recv_timeout(SIGNAL_POLL) {
                    Ok(n) => Some(n),
                    Err(RecvTimeoutError::Timeout) => None,
                    Err(RecvTimeoutError::Disconnected) => break,
                };
                if interrupt.is_some() {
                    continue; // stopping: wait for the runs to return
                }
                Python::attach(|py| {
                    if let Err(e) = py.check_signals() {
                        cancel_flag.store(true, Ordering::Relaxed);
                        interrupt = Some(e);
                        return;
                    }
                    if let (Some(n), Some(callback), None) = (event, &progress, &callback_error)
                        && let Err(e) = callback.call1(py, (n,))
                    {
                        // A Ctrl-C that lands while the callback runs is raised inside it:
                        // it (or a SystemExit, anything not an Exception) stops the runs like
                        // a signal seen here, rather than being kept for after them.
                        if e.is_instance_of::<pyo3::exceptions::PyException>(py) {
                            callback_error = Some(e);
                        } else {
                            cancel_flag.store(true, Ordering::Relaxed);
                            interrupt = Some(e);
                        }
                    }
                });
            }
            let outcome = worker
                .join()
                .unwrap_or_else(Err)
                .map_err(|payload| panic_err(payload.as_ref()));
            (outcome, interrupt, callback_error)
        })
    });
    let outcome = match (outcome, interrupt) {
        // Interrupted: the runs that finished ride on the KeyboardInterrupt (a run's own
        // error, if one failed meanwhile, is dropped for the interrupt).
        (Ok(Ok(outcome)), Some(e)) => return Err(with_finished_runs(py, e, &outcome)),
        (_, Some(e)) => return Err(e),
        (outcome, None) => outcome?.py()?,
    };
    if outcome.cancelled {
        let e = crate::errors::core_err(ibsr_core::Error::Cancelled);
        return Err(with_finished_runs(py, e, &outcome));
    }
    if let Some(e) = callback_error {
        return Err(e);
    }
    outcome
        .finished
        .iter()
        .map(|(_, r)| record_to_dict(py, r))
        .collect()
}

/// `error` with the runs of a stopped batch that had finished as its attribute
/// ``finished_runs``: a list of ``(run index, record dict)`` in run order (the index counts
/// from the start of the batch, ``first_run`` included), so that a caller can keep them.
fn with_finished_runs(py: Python<'_>, error: PyErr, outcome: &RangeOutcome) -> PyErr {
    let finished: PyResult<Vec<(usize, Bound<'_, PyDict>)>> = outcome
        .finished
        .iter()
        .map(|(i, r)| Ok((*i, record_to_dict(py, r)?)))
        .collect();
    let attached = finished.and_then(|runs| error.value(py).setattr("finished_runs", runs));
    match attached {
        Ok(()) => error,
        Err(e) => e,
    }
}
