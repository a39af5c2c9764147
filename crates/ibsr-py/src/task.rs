//! `ibsr._core.Task`: one navigation task (sim's grid or wheels task, or core's grid world)
//! behind a single Python class, and the `Env` enum the training loop runs on.

use ibsr_core::gridworld::GridWorld;
use ibsr_core::{Env, StateSpace, Transition};
use ibsr_sim::{CellGrid, Scene};
use numpy::PyArray1;
use pyo3::prelude::*;

use crate::convert::{action_index, vector_to_numpy};
use crate::errors::{IntoPyResult, Kind, new_err};
use crate::scene::scene_from_py;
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

/// The kinds of task [`TaskSpec`] builds.
pub const TASK_KINDS: [&str; 1] = ["gridworld"];

/// What builds a task: its kind, its scene, and its configuration overrides (JSON).
///
/// `run_experiment` builds one fresh task per run from the same spec, on worker threads.
#[derive(Debug, Clone)]
pub struct TaskSpec {
    kind: String,
    scene: Scene,
    params: Option<String>,
}

impl TaskSpec {
    /// A spec, checked by building its task once (so errors surface with their own type).
    pub fn new(kind: &str, scene: Scene, params: Option<String>) -> PyResult<(Self, AnyTask)> {
        let spec = TaskSpec {
            kind: kind.to_string(),
            scene,
            params,
        };
        let task = spec.build_py()?;
        Ok((spec, task))
    }

    /// Builds the task, errors as Python exceptions.
    pub fn build_py(&self) -> PyResult<AnyTask> {
        match self.kind.as_str() {
            "gridworld" => {
                if let Some(params) = &self.params {
                    return Err(new_err(
                        Kind::Config,
                        format!(
                            "the gridworld task takes no parameters (got {params}); its cells, \
                             start and goal come from the scene"
                        ),
                    ));
                }
                gridworld_of_scene(&self.scene).py().map(AnyTask::World)
            }
            other => Err(new_err(
                Kind::Config,
                format!("unknown task `{other}`: expected one of {TASK_KINDS:?}"),
            )),
        }
    }

    /// Builds the task, errors as core errors (for `run_many`'s worker threads).
    pub fn build(&self) -> ibsr_core::Result<AnyTask> {
        match self.kind.as_str() {
            "gridworld" => gridworld_of_scene(&self.scene).map(AnyTask::World),
            other => Err(ibsr_core::Error::InvalidConfig(format!(
                "unknown task `{other}`"
            ))),
        }
    }
}

/// Core's grid world over a scene's cells: a cell is a wall when an obstacle overlaps it; the
/// start and goal are the cells holding the scene's start and goal points. No physics, no
/// sonars: the reward is +R on the goal cell and −R for bumping into a wall or the edge.
pub fn gridworld_of_scene(scene: &Scene) -> ibsr_core::Result<GridWorld> {
    let cells = CellGrid::new(scene);
    let (nx, ny) = cells.shape();
    let walls: Vec<[usize; 2]> = (0..ny)
        .flat_map(|j| (0..nx).map(move |i| [i, j]))
        .filter(|&[i, j]| cells.is_blocked(i as i64, j as i64))
        .collect();
    let (sx, sy) = cells.cell_of([scene.start.x, scene.start.y]);
    let (gx, gy) = cells.cell_of(scene.goal_position());
    GridWorld::new(nx, ny, &walls, [sx, sy], [gx, gy])?.with_cell_size(scene.cell_size)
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
    /// The task of kind ``task`` on ``scene`` (a Scene, a built-in name or a TOML path),
    /// with configuration overrides ``params`` (a dict; unknown keys are ConfigError).
    ///
    /// Kinds: ``"gridworld"`` is the scene's cells without physics (core's grid world).
    #[new]
    #[pyo3(signature = (scene = None, task = "gridworld", params = None))]
    fn new(
        py: Python<'_>,
        scene: Option<&Bound<'_, PyAny>>,
        task: &str,
        params: Option<&Bound<'_, pyo3::types::PyDict>>,
    ) -> PyResult<Self> {
        let scene = match scene {
            Some(s) => scene_from_py(s)?,
            None => Scene::builtin("maze4x4").py()?,
        };
        let params = params_json(py, params)?;
        let (_, inner) = TaskSpec::new(task, scene, params)?;
        Ok(Self { inner })
    }

    /// The task kinds the constructor accepts.
    #[staticmethod]
    fn kinds() -> Vec<&'static str> {
        TASK_KINDS.to_vec()
    }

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

/// The JSON text of a dict of task overrides, or `None` for no dict / an empty one.
pub fn params_json(
    py: Python<'_>,
    params: Option<&Bound<'_, pyo3::types::PyDict>>,
) -> PyResult<Option<String>> {
    match params {
        Some(p) if !p.is_empty() => {
            let text = py
                .import("json")?
                .call_method1("dumps", (p,))
                .map_err(|e| {
                    new_err(
                        Kind::Config,
                        format!("task parameters are not JSON-serialisable: {e}"),
                    )
                })?;
            Ok(Some(text.extract()?))
        }
        _ => Ok(None),
    }
}
