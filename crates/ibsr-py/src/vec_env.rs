//! `ibsr._core.VecTask`: sim's batch step over N tasks, writing into NumPy arrays in place.
//!
//! `ibsr.vector.NavigationVectorEnv` owns the arrays and the Gymnasium seeding; this class
//! only checks the actions and hands the arrays' memory to `ibsr_sim::VecTask` with the GIL
//! released (docs/design.md §6).
//!
//! The class is `frozen` and keeps its state behind a mutex taken with `try_lock`: a second
//! thread calling into a batch that is stepping (with the GIL released) gets a `BusyError`
//! instead of pyo3's untyped "Already borrowed" `RuntimeError`. The seeds are copied out of
//! their NumPy array before the GIL is released, because Python code may write to that
//! array meanwhile.

use std::sync::{Mutex, MutexGuard};

use ibsr_core::Env;
use ibsr_sim::{AnyTask, StepBuffers, VecTask};
use numpy::{PyArray1, PyArray2, PyArray3, PyArrayMethods, PyReadonlyArray1};
use pyo3::prelude::*;

use crate::convert::{Flag, Float, Int, Text, count, dict};
use crate::errors::{IntoPyResult, Kind, build_err, detach_guarded, new_err};
use crate::py_task::{render_task, task_spec};
use crate::render;
use crate::scene::scene_from_py;
use crate::space::PyStateSpace;

/// ``num_envs`` tasks of one kind stepped as one batch across cores (the engine of
/// ``ibsr.vector.NavigationVectorEnv``; use that class unless you manage the arrays yourself).
///
/// ``VecTask(num_envs, scene, task, params, max_episode_steps)`` builds the sub-tasks as
/// ``Task(scene, task, params)`` would. ``reset`` and ``step`` return new arrays, written in
/// place by the batch step: observations int64 (N,), rewards float64 (N,), terminated and
/// truncated bool (N,), heuristic float64 (N, n_actions). A sub-task whose episode ended
/// (terminated, or truncated after ``max_episode_steps`` steps) is reset by the next step
/// with its entry of ``reset_seeds`` (Gymnasium's NEXT_STEP autoreset). One thread at a
/// time: a call while another thread's call runs raises ``BusyError``.
#[pyclass(module = "ibsr._core", name = "VecTask", frozen)]
pub struct PyVecTask {
    state: Mutex<Batch>,
    /// Fixed at construction, readable while a step runs.
    num_envs: usize,
    n_actions: usize,
    n_states: usize,
    max_episode_steps: Option<u64>,
    state_space: ibsr_core::StateSpace,
}

/// What one call into a [`PyVecTask`] works on, with the lock held.
struct Batch {
    inner: VecTask<AnyTask>,
    /// The last batch of actions as indices (kept to avoid an allocation per step).
    actions: Vec<usize>,
    /// The last batch of seeds, copied out of Python's array (likewise kept).
    seeds: Vec<u64>,
}

#[pymethods]
impl PyVecTask {
    /// ``num_envs`` sub-tasks of kind ``task`` on ``scene`` with overrides ``params``;
    /// episodes truncated after ``max_episode_steps`` steps (None: never).
    #[new]
    #[pyo3(
        signature = (num_envs, scene = None, task = Text::of("grid"), params = None, max_episode_steps = None),
        text_signature = "(num_envs, scene=None, task='grid', params=None, max_episode_steps=None)"
    )]
    fn new(
        py: Python<'_>,
        num_envs: Int,
        scene: Option<&Bound<'_, PyAny>>,
        task: Text,
        params: Option<&Bound<'_, PyAny>>,
        max_episode_steps: Option<Int>,
    ) -> PyResult<Self> {
        let task = task.get("task")?;
        let params = dict("params", params)?;
        let n = count("num_envs", &num_envs)?;
        // Before anything is built: a huge `num_envs` is an error, not an allocation.
        ibsr_sim::vec_task::check_len(n).py()?;
        let limit = max_episode_steps
            .map(|m| count("max_episode_steps", &m).map(|m| m as u64))
            .transpose()?;
        let scene = match scene {
            Some(s) => scene_from_py(s)?,
            None => ibsr_sim::Scene::builtin("maze4x4").py()?,
        };
        let spec = task_spec(&task, scene, params)?;
        let tasks = detach_guarded(py, || {
            (0..n).map(|_| spec.build()).collect::<Result<Vec<_>, _>>()
        })?
        .map_err(build_err)?;
        let inner = VecTask::new(tasks, limit).py()?;
        Ok(PyVecTask {
            num_envs: inner.len(),
            n_actions: inner.n_actions(),
            n_states: inner.task(0).state_space().n_states(),
            max_episode_steps: inner.max_episode_steps(),
            state_space: inner.task(0).state_space().clone(),
            state: Mutex::new(Batch {
                inner,
                actions: vec![0; n],
                seeds: vec![0; n],
            }),
        })
    }

    /// Number of sub-tasks.
    #[getter]
    fn num_envs(&self) -> usize {
        self.num_envs
    }

    /// Number of actions of each sub-task.
    #[getter]
    fn n_actions(&self) -> usize {
        self.n_actions
    }

    /// Number of states of each sub-task.
    #[getter]
    fn n_states(&self) -> usize {
        self.n_states
    }

    /// The factored state space of each sub-task.
    #[getter]
    fn state_space(&self) -> PyStateSpace {
        PyStateSpace::from(&self.state_space)
    }

    /// The time limit in steps, or None.
    #[getter]
    fn max_episode_steps(&self) -> Option<u64> {
        self.max_episode_steps
    }

    /// Resets sub-task ``i`` with ``seeds[i]``; returns new arrays of the start states
    /// (int64, (N,)) and heuristics (float64, (N, n_actions)).
    fn reset<'py>(&self, py: Python<'py>, seeds: &Bound<'py, PyAny>) -> PyResult<ResetArrays<'py>> {
        let seeds = typed_array::<u64>("seeds", "uint64", seeds)?;
        let mut guard = self.batch()?;
        let batch = &mut *guard;
        copy_seeds(&mut batch.seeds, "seeds", &seeds)?;
        let (n, k) = (self.num_envs, self.n_actions);
        let arrays = (
            PyArray1::<i64>::zeros(py, n, false),
            PyArray2::<f64>::zeros(py, [n, k], false),
        );
        {
            let (mut obs, mut heuristic) = (arrays.0.readwrite(), arrays.1.readwrite());
            let observations = contiguous("observations", obs.as_slice_mut())?;
            let heuristic = contiguous("heuristic", heuristic.as_slice_mut())?;
            let (inner, seeds) = (&mut batch.inner, &batch.seeds);
            detach_guarded(py, || {
                inner.reset_with_seeds(seeds, observations, heuristic)
            })?
            .py()?;
        }
        Ok(arrays)
    }

    /// One batch step: sub-task ``i`` takes ``actions[i]``, or is reset with
    /// ``reset_seeds[i]`` if its last step ended its episode. Returns new arrays
    /// ``(observations, rewards, terminated, truncated, heuristic)`` and the number of
    /// episodes that ended. Every action is checked first: on an error no sub-task has moved.
    fn step<'py>(
        &self,
        py: Python<'py>,
        actions: &Bound<'py, PyAny>,
        reset_seeds: &Bound<'py, PyAny>,
    ) -> PyResult<(StepArrays<'py>, usize)> {
        let actions = typed_array::<i64>("actions", "int64", actions)?;
        let reset_seeds = typed_array::<u64>("reset_seeds", "uint64", reset_seeds)?;
        let mut guard = self.batch()?;
        let batch = &mut *guard;
        let actions = contiguous("actions", actions.as_slice())?;
        if actions.len() != batch.actions.len() {
            return Err(new_err(
                Kind::ShapeMismatch,
                format!(
                    "shape mismatch for `actions`: expected ({},), got ({},)",
                    batch.actions.len(),
                    actions.len()
                ),
            ));
        }
        let n_actions = self.n_actions;
        for (i, (&a, slot)) in actions.iter().zip(batch.actions.iter_mut()).enumerate() {
            *slot = usize::try_from(a)
                .ok()
                .filter(|&a| a < n_actions)
                .ok_or_else(|| {
                    new_err(
                        Kind::ActionOutOfRange,
                        format!("actions[{i}] = {a} out of range: there are {n_actions} actions"),
                    )
                })?;
        }
        copy_seeds(&mut batch.seeds, "reset_seeds", &reset_seeds)?;
        let n = self.num_envs;
        let arrays = (
            PyArray1::<i64>::zeros(py, n, false),
            PyArray1::<f64>::zeros(py, n, false),
            PyArray1::<bool>::zeros(py, n, false),
            PyArray1::<bool>::zeros(py, n, false),
            PyArray2::<f64>::zeros(py, [n, n_actions], false),
        );
        {
            let (mut obs, mut rewards, mut term, mut trunc, mut heuristic) = (
                arrays.0.readwrite(),
                arrays.1.readwrite(),
                arrays.2.readwrite(),
                arrays.3.readwrite(),
                arrays.4.readwrite(),
            );
            let out = StepBuffers {
                observations: contiguous("observations", obs.as_slice_mut())?,
                rewards: contiguous("rewards", rewards.as_slice_mut())?,
                terminated: contiguous("terminated", term.as_slice_mut())?,
                truncated: contiguous("truncated", trunc.as_slice_mut())?,
                heuristic: contiguous("heuristic", heuristic.as_slice_mut())?,
            };
            let (inner, actions, reset_seeds) = (&mut batch.inner, &batch.actions, &batch.seeds);
            detach_guarded(py, || {
                inner.step_with_reset_seeds(actions, reset_seeds, out)
            })?
            .py()?;
        }
        let ended = (0..n).filter(|&i| batch.inner.pending_reset(i)).count();
        Ok((arrays, ended))
    }

    /// The current frame of sub-task ``index`` as a (height, width, 3) uint8 array (see
    /// ``Task.render``).
    #[pyo3(
        signature = (
            index, *, pixels_per_metre = None, margin = Int::Value(12),
            show_cells = Flag::of(true), show_start = Flag::of(true)
        ),
        text_signature = "($self, index, *, pixels_per_metre=None, margin=12, show_cells=True, show_start=True)"
    )]
    fn render<'py>(
        &self,
        py: Python<'py>,
        index: Int,
        pixels_per_metre: Option<Float>,
        margin: Int,
        show_cells: Flag,
        show_start: Flag,
    ) -> PyResult<Bound<'py, PyArray3<u8>>> {
        let n = self.num_envs;
        let index = index.get("index")?;
        let i = usize::try_from(index)
            .ok()
            .filter(|&i| i < n)
            .ok_or_else(|| {
                new_err(
                    Kind::InvalidParameter,
                    format!("invalid parameter `index` = {index}: must lie in 0..{n}"),
                )
            })?;
        let image = render_task(self.batch()?.inner.task(i), |scene| {
            render::options(scene, pixels_per_metre, margin, show_cells, show_start)
        })?;
        render::image_to_numpy(py, image)
    }

    fn __repr__(&self) -> String {
        let kind = match self.state.try_lock() {
            Ok(batch) => format!("{:?}", batch.inner.task(0).kind()),
            Err(_) => "...".to_string(),
        };
        format!(
            "VecTask({kind}, num_envs={}, states={}, actions={})",
            self.num_envs, self.n_states, self.n_actions
        )
    }
}

impl PyVecTask {
    /// The batch, or `BusyError` if another call holds it.
    fn batch(&self) -> PyResult<MutexGuard<'_, Batch>> {
        crate::exclusive::lock(&self.state, "this VecTask")
    }
}

/// Copies `array` (one seed per sub-task, C-contiguous) into `into`.
fn copy_seeds(into: &mut [u64], name: &str, array: &PyReadonlyArray1<'_, u64>) -> PyResult<()> {
    let seeds = contiguous(name, array.as_slice())?;
    if seeds.len() != into.len() {
        return Err(new_err(
            Kind::ShapeMismatch,
            format!(
                "shape mismatch for `{name}`: expected ({},), got ({},)",
                into.len(),
                seeds.len()
            ),
        ));
    }
    into.copy_from_slice(seeds);
    Ok(())
}

/// What a reset returns: observations, heuristic.
type ResetArrays<'py> = (Bound<'py, PyArray1<i64>>, Bound<'py, PyArray2<f64>>);

/// What a batch step returns: observations, rewards, terminated, truncated, heuristic.
type StepArrays<'py> = (
    Bound<'py, PyArray1<i64>>,
    Bound<'py, PyArray1<f64>>,
    Bound<'py, PyArray1<bool>>,
    Bound<'py, PyArray1<bool>>,
    Bound<'py, PyArray2<f64>>,
);

/// A 1-D NumPy array of `T` (`dtype` names it), read-only, or `InvalidTypeError` naming
/// `name`: the batch takes the arrays `NavigationVectorEnv` builds, and converts nothing.
fn typed_array<'py, T: numpy::Element>(
    name: &str,
    dtype: &str,
    value: &Bound<'py, PyAny>,
) -> PyResult<PyReadonlyArray1<'py, T>> {
    let wrong = || {
        let what = match value.cast::<numpy::PyUntypedArray>() {
            Ok(a) => {
                use numpy::PyUntypedArrayMethods;
                format!(
                    "a {}-D array of dtype {}",
                    a.ndim(),
                    a.dtype().str().map(|s| s.to_string()).unwrap_or_default()
                )
            }
            Err(_) => crate::convert::type_name(value),
        };
        new_err(
            Kind::InvalidType,
            format!("invalid parameter `{name}`: expected a 1-D {dtype} NumPy array, got {what}"),
        )
    };
    let array = value.cast::<PyArray1<T>>().map_err(|_| wrong())?;
    array.try_readonly().map_err(|_| {
        new_err(
            Kind::Busy,
            format!("`{name}` is being written elsewhere (a mutable borrow of the array)"),
        )
    })
}

/// The memory of an array, which must be C-contiguous (the vector env allocates its own).
fn contiguous<T>(name: &str, slice: Result<T, numpy::AsSliceError>) -> PyResult<T> {
    slice.map_err(|_| {
        new_err(
            Kind::ShapeMismatch,
            format!("`{name}` must be a C-contiguous array"),
        )
    })
}
