//! `ibsr._core.Task`: one navigation task (sim's grid or wheels task, or core's grid world)
//! behind a single Python class, and the `Env` enum the training loop runs on.

use ibsr_core::gridworld::GridWorld;
use ibsr_core::{Env, StateSpace, Transition};
use numpy::PyArray1;
use pyo3::prelude::*;

use crate::convert::{action_index, vector_to_numpy};
use crate::errors::IntoPyResult;
use crate::space::PyStateSpace;

/// Every task ibsr can train on, so one Python class and one `run_many` cover them all.
#[derive(Debug, Clone)]
pub enum AnyTask {
    /// Core's pure-Rust grid world (no physics).
    World(GridWorld),
}

impl AnyTask {
    /// Short name of the task kind: `"gridworld"`, `"grid"` or `"wheels"`.
    pub fn kind(&self) -> &'static str {
        match self {
            AnyTask::World(_) => "gridworld",
        }
    }
}

impl Env for AnyTask {
    fn state_space(&self) -> &StateSpace {
        match self {
            AnyTask::World(t) => t.state_space(),
        }
    }

    fn n_actions(&self) -> usize {
        match self {
            AnyTask::World(t) => t.n_actions(),
        }
    }

    fn reset(&mut self, seed: u64) -> ibsr_core::Result<usize> {
        match self {
            AnyTask::World(t) => t.reset(seed),
        }
    }

    fn step(&mut self, action: usize) -> ibsr_core::Result<Transition> {
        match self {
            AnyTask::World(t) => t.step(action),
        }
    }

    fn heuristic(&self, out: &mut [f64]) {
        match self {
            AnyTask::World(t) => t.heuristic(out),
        }
    }

    fn position(&self) -> [f64; 2] {
        match self {
            AnyTask::World(t) => t.position(),
        }
    }
}

/// A navigation task the learners can run on, stepped from Python or trained on in Rust.
///
/// ``Task.gridworld(text)`` builds core's grid world (no physics) from a text map: one line
/// per row, top row first, ``#`` wall, ``S`` start, ``G`` goal, ``.`` free.
///
/// ``reset(seed)`` returns the start state; ``step(action)`` returns
/// ``(next_state, reward, terminated, truncated, collision)``; ``heuristic()`` the cost
/// I(s'_a) (metres to the goal from each action's predicted next position).
#[pyclass(module = "ibsr._core", name = "Task")]
pub struct PyTask {
    inner: AnyTask,
}

impl PyTask {
    /// The task.
    pub fn inner(&self) -> &AnyTask {
        &self.inner
    }

    /// The task, mutably.
    pub fn inner_mut(&mut self) -> &mut AnyTask {
        &mut self.inner
    }

    /// The Task behind `value`: a Task itself, or an ibsr Gymnasium env (wrappers are
    /// unwrapped through `.unwrapped`, and the env keeps its Task in `.task`).
    pub fn unwrap_env<'py>(value: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyTask>> {
        if let Ok(task) = value.cast::<PyTask>() {
            return Ok(task.clone());
        }
        let inner = value
            .getattr("unwrapped")
            .and_then(|env| env.getattr("task"))
            .ok();
        match inner.as_ref().map(|t| t.cast::<PyTask>()) {
            Some(Ok(task)) => Ok(task.clone()),
            _ => Err(pyo3::exceptions::PyTypeError::new_err(format!(
                "expected an ibsr environment or Task, got {}",
                value.get_type().name()?
            ))),
        }
    }
}

#[pymethods]
impl PyTask {
    /// Core's grid world from a text map (see the class docstring); cells of ``cell_size``
    /// metres, reward +``reward`` at the goal and -``reward`` for bumping into a wall.
    #[staticmethod]
    #[pyo3(signature = (text, *, cell_size = 0.5, reward = 10.0))]
    fn gridworld(text: &str, cell_size: f64, reward: f64) -> PyResult<Self> {
        let world = GridWorld::parse(text)
            .py()?
            .with_cell_size(cell_size)
            .py()?
            .with_reward(reward)
            .py()?;
        Ok(Self {
            inner: AnyTask::World(world),
        })
    }

    /// ``"gridworld"``, ``"grid"`` or ``"wheels"``.
    #[getter]
    fn kind(&self) -> &'static str {
        self.inner.kind()
    }

    /// The factored state space.
    #[getter]
    fn state_space(&self) -> PyStateSpace {
        PyStateSpace {
            inner: self.inner.state_space().clone(),
        }
    }

    /// Number of states.
    #[getter]
    fn n_states(&self) -> usize {
        self.inner.state_space().n_states()
    }

    /// Number of discrete actions.
    #[getter]
    fn n_actions(&self) -> usize {
        self.inner.n_actions()
    }

    /// Starts an episode (all its randomness derives from ``seed``); returns the state.
    fn reset(&mut self, seed: u64) -> PyResult<usize> {
        self.inner.reset(seed).py()
    }

    /// Executes ``action``: ``(next_state, reward, terminated, truncated, collision)``.
    fn step(&mut self, action: i64) -> PyResult<(usize, f64, bool, bool, bool)> {
        let a = action_index(action, self.inner.n_actions())?;
        let t = self.inner.step(a).py()?;
        Ok((
            t.next_state,
            t.reward,
            t.terminated,
            t.truncated,
            t.collision,
        ))
    }

    /// I(s'_a) for every action: metres from each action's predicted next position to the
    /// goal.
    fn heuristic<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        let mut out = vec![0.0; self.inner.n_actions()];
        self.inner.heuristic(&mut out);
        vector_to_numpy(py, &out)
    }

    /// The robot's position ``(x, y)`` in metres.
    #[getter]
    fn position(&self) -> (f64, f64) {
        let [x, y] = self.inner.position();
        (x, y)
    }

    fn __repr__(&self) -> String {
        format!(
            "Task({:?}, states={}, actions={})",
            self.inner.kind(),
            self.inner.state_space().n_states(),
            self.inner.n_actions()
        )
    }
}
