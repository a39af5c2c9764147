//! `ibsr._core.Task`: a navigation task stepped from Python or trained on in Rust.

use ibsr_core::Env;
use ibsr_core::gridworld::GridWorld;
use ibsr_sim::Scene;
use numpy::PyArray1;
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::convert::{action_index, vector_to_numpy};
use ibsr_sim::{AnyTask, TaskKind, TaskSpec};

use crate::errors::{IntoPyResult, Kind, build_err, detach_guarded, new_err};
use crate::render;
use crate::scene::{PyScene, scene_from_py};
use crate::space::PyStateSpace;

/// A navigation task the learners can run on, stepped from Python or trained on in Rust.
///
/// ``Task(scene, task, params)`` builds the task of kind ``task`` on ``scene``:
/// ``"grid"`` (cell moves driven on the simulated robot), ``"wheels"`` (wheel-speed actions,
/// 1 s steps) or ``"gridworld"`` (the scene's cells without physics).
/// ``Task.gridworld(text)`` builds core's grid world from a text map: one line per row, top
/// row first, ``#`` wall, ``S`` start, ``G`` goal, ``.`` free.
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
    /// ``scene`` defaults to ``"maze4x4"``. ``params`` overrides fields of the task's
    /// configuration (see ``.config`` for the full set and its defaults).
    #[new]
    #[pyo3(signature = (scene = None, task = "grid", params = None))]
    fn new(
        scene: Option<&Bound<'_, PyAny>>,
        task: &str,
        params: Option<&Bound<'_, pyo3::types::PyDict>>,
    ) -> PyResult<Self> {
        let scene = match scene {
            Some(s) => scene_from_py(s)?,
            None => Scene::builtin("maze4x4").py()?,
        };
        let inner = task_spec(task, scene, params)?.build().map_err(build_err)?;
        Ok(Self { inner })
    }

    /// The task kinds the constructor accepts.
    #[staticmethod]
    fn kinds() -> Vec<&'static str> {
        TaskKind::names().to_vec()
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
            inner: AnyTask::GridWorld {
                world: Box::new(world),
                scene: None,
            },
        })
    }

    /// ``"gridworld"``, ``"grid"`` or ``"wheels"``.
    #[getter]
    fn kind(&self) -> &'static str {
        self.inner.kind().name()
    }

    /// The factored state space.
    #[getter]
    fn state_space(&self) -> PyStateSpace {
        PyStateSpace::from(self.inner.state_space())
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
    fn reset(&mut self, py: Python<'_>, seed: u64) -> PyResult<usize> {
        let inner = &mut self.inner;
        detach_guarded(py, || inner.reset(seed))?.py()
    }

    /// Executes ``action``: ``(next_state, reward, terminated, truncated, collision)``.
    fn step(&mut self, py: Python<'_>, action: i64) -> PyResult<(usize, f64, bool, bool, bool)> {
        let a = action_index(action, self.inner.n_actions())?;
        let t = match &mut self.inner {
            // A grid-world step takes nanoseconds: releasing the GIL would cost more.
            AnyTask::GridWorld { world, .. } => world.step(a).py()?,
            // A physical step simulates up to seconds of robot time: let other threads run.
            inner => detach_guarded(py, || inner.step(a))?.py()?,
        };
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
        let mut out = [0.0; 16];
        let n = self.inner.n_actions();
        if n <= out.len() {
            self.inner.heuristic(&mut out[..n]);
            return vector_to_numpy(py, &out[..n]);
        }
        let mut out = vec![0.0; n];
        self.inner.heuristic(&mut out);
        vector_to_numpy(py, &out)
    }

    /// The robot's position ``(x, y)`` in metres.
    #[getter]
    fn position(&self) -> (f64, f64) {
        let [x, y] = self.inner.position();
        (x, y)
    }

    /// The robot's pose ``(x, y, theta)`` (metres, radians), or None for the grid world.
    #[getter]
    fn pose(&self) -> Option<(f64, f64, f64)> {
        self.inner.pose().map(|p| (p.x, p.y, p.theta))
    }

    /// The 16 sonar readings (metres, capped at the 1 m range), or None for the grid world.
    fn sonar<'py>(&self, py: Python<'py>) -> Option<Bound<'py, PyArray1<f64>>> {
        self.inner.sonar().map(|s| vector_to_numpy(py, &s))
    }

    /// The current frame as a (height, width, 3) uint8 array: the scene, the robot with its
    /// sonar cones, and the trajectory since the last reset (the grid world draws the robot's
    /// cell centre, without sonars).
    #[pyo3(signature = (*, pixels_per_metre = 100.0, margin = 12, show_cells = true, show_start = true))]
    fn render<'py>(
        &self,
        py: Python<'py>,
        pixels_per_metre: f64,
        margin: i64,
        show_cells: bool,
        show_start: bool,
    ) -> PyResult<Bound<'py, numpy::PyArray3<u8>>> {
        let options = render::options(pixels_per_metre, margin, show_cells, show_start)?;
        let image = render_task(&self.inner, &options)?;
        render::image_to_numpy(py, image)
    }

    /// The robot's positions since the last reset, a (k, 2) float64 array (metres); the grid
    /// world keeps none (an empty array).
    #[getter]
    fn trajectory<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, numpy::PyArray2<f64>>> {
        let points = self.inner.trajectory();
        let flat: Vec<f64> = points.iter().flatten().copied().collect();
        crate::convert::table_to_numpy(py, &flat, points.len(), 2)
    }

    /// What each action does: the move names (E, NE, N, NW, W, SW, S, SE, stay) of the grid
    /// tasks, the (left, right) wheel speeds in rad/s of the wheels task.
    #[getter]
    fn action_names(&self) -> Vec<String> {
        match &self.inner {
            AnyTask::Wheels(_) => ibsr_sim::WHEELS_ACTIONS
                .iter()
                .map(|(l, r)| format!("wheels({l:+}, {r:+})"))
                .collect(),
            _ => ibsr_sim::GRID_ACTION_NAMES
                .iter()
                .map(|n| n.to_string())
                .collect(),
        }
    }

    /// The scene, or None for a grid world built from text.
    #[getter]
    fn scene(&self) -> Option<PyScene> {
        self.inner.scene().map(|s| PyScene::from(s.clone()))
    }

    /// The optimal route's length: the least number of moves from the start to the goal on
    /// the task's own cell graph (grid: moves whose straight drive between cell centres
    /// leaves the body's half-width clear of every wall; gridworld: its own move rules), or
    /// None when the goal cannot be reached. The wheels task has no cell moves
    /// (``ibsr.InvalidParameterError``). A run's first goal step (0-based) took
    /// ``first_goal_step + 1`` moves.
    fn optimal_moves(&self) -> PyResult<Option<usize>> {
        self.inner.optimal_moves().py()
    }

    /// The task's complete configuration as a dict (``{}`` for the grid world).
    #[getter]
    fn config<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        match self.inner.config() {
            Some(config) => pythonize::pythonize(py, &config)
                .map_err(|e| new_err(Kind::Ibsr, format!("the task's configuration: {e}"))),
            None => Ok(PyDict::new(py).into_any()),
        }
    }

    fn __repr__(&self) -> String {
        format!(
            "Task({:?}, states={}, actions={})",
            self.inner.kind().name(),
            self.inner.state_space().n_states(),
            self.inner.n_actions()
        )
    }
}

/// The spec of a task of kind `task` (its Python name) on `scene`, with the configuration
/// overrides `params` (no dict or an empty one keeps every default).
pub fn task_spec(
    task: &str,
    scene: Scene,
    params: Option<&Bound<'_, PyDict>>,
) -> PyResult<TaskSpec> {
    let kind: TaskKind = task.parse().map_err(build_err)?;
    let params = match params {
        Some(p) if !p.is_empty() => Some(crate::convert::config_value("task parameters", p)?),
        _ => None,
    };
    Ok(TaskSpec::new(kind, scene, params))
}

/// The current frame of `task`: the scene, the robot with its sonar cones, and the trajectory
/// since the last reset (a grid world built from text has no scene and cannot be drawn).
pub fn render_task(task: &AnyTask, options: &ibsr_sim::RenderOptions) -> PyResult<ibsr_sim::Image> {
    Ok(match task {
        AnyTask::Grid(t) => t.render(options),
        AnyTask::Wheels(t) => t.render(options),
        AnyTask::GridWorld { world, scene } => {
            let scene = scene.as_deref().ok_or_else(|| {
                new_err(
                    Kind::Env,
                    "this grid world was built from text and has no scene to draw",
                )
            })?;
            let [x, y] = world.position();
            render::draw(
                scene,
                options,
                Some(ibsr_sim::Pose::new(x, y, 0.0)),
                None,
                &[],
            )?
        }
    })
}
