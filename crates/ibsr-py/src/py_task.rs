//! `ibsr._core.Task`: a navigation task stepped from Python or trained on in Rust.

use ibsr_core::Env;
use ibsr_core::gridworld::GridWorld;
use ibsr_sim::Scene;
use numpy::PyArray1;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyTuple};

use std::sync::{Mutex, MutexGuard};

use crate::convert::{Flag, Float, Int, Seed, Text, action_index, dict, vector_to_numpy};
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
///
/// One call at a time: a call while another thread's call on the same task runs raises
/// ``BusyError``. A task pickles (and copies) as the recipe it was built from: the copy is a
/// new task of the same kind, scene and configuration, before its first ``reset``.
#[pyclass(module = "ibsr._core", name = "Task", frozen)]
pub struct PyTask {
    inner: Mutex<AnyTask>,
    recipe: Recipe,
}

/// What a task was built from, so that it can be built again (pickling, ``copy``).
enum Recipe {
    /// ``Task(scene, task, params)``: `params` as given (None: every default).
    Spec {
        scene: Scene,
        kind: &'static str,
        params: Option<Py<PyDict>>,
    },
    /// ``Task.gridworld(text, cell_size, reward)``.
    GridWorld {
        text: String,
        cell_size: f64,
        reward: f64,
    },
}

impl PyTask {
    /// The task, or `BusyError` if another call holds it.
    pub fn lock(&self) -> PyResult<MutexGuard<'_, AnyTask>> {
        crate::exclusive::lock(&self.inner, "this Task")
    }

    /// The Task behind `value`: a Task itself, or an ibsr Gymnasium env (wrappers are
    /// unwrapped through `.unwrapped`, and the env keeps its Task in `.task`); anything else
    /// is an `InvalidTypeError` naming the parameter `name`.
    pub fn unwrap_env<'py>(name: &str, value: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyTask>> {
        if let Ok(task) = value.cast::<PyTask>() {
            return Ok(task.clone());
        }
        let inner = value
            .getattr("unwrapped")
            .and_then(|env| env.getattr("task"))
            .ok();
        match inner.as_ref().map(|t| t.cast::<PyTask>()) {
            Some(Ok(task)) => Ok(task.clone()),
            _ => Err(new_err(
                Kind::InvalidType,
                format!(
                    "invalid parameter `{name}`: expected an ibsr environment or Task, got {}",
                    crate::convert::type_name(value)
                ),
            )),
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
    #[pyo3(
        signature = (scene = None, task = Text::of("grid"), params = None),
        text_signature = "(scene=None, task='grid', params=None)"
    )]
    fn new(
        scene: Option<&Bound<'_, PyAny>>,
        task: Text,
        params: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<Self> {
        let task = task.get("task")?;
        let task = task.as_str();
        let params = dict("params", params)?;
        let scene = match scene {
            Some(s) => scene_from_py(s)?,
            None => Scene::builtin("maze4x4").py()?,
        };
        let spec = task_spec(task, scene.clone(), params)?;
        let inner = spec.build().map_err(build_err)?;
        let kind = inner.kind().name();
        // A copy of the overrides: the caller may change their dict afterwards.
        let params = params.map(|p| p.copy().map(Bound::unbind)).transpose()?;
        Ok(Self {
            inner: Mutex::new(inner),
            recipe: Recipe::Spec {
                scene,
                kind,
                params,
            },
        })
    }

    /// The task kinds the constructor accepts.
    #[staticmethod]
    fn kinds() -> Vec<&'static str> {
        TaskKind::names().to_vec()
    }

    /// Core's grid world from a text map (see the class docstring); cells of ``cell_size``
    /// metres, reward +``reward`` at the goal and -``reward`` for bumping into a wall.
    #[staticmethod]
    #[pyo3(
        signature = (text, cell_size = Float::of(0.5), reward = Float::of(10.0)),
        text_signature = "(text, cell_size=0.5, reward=10.0)"
    )]
    fn gridworld(text: Text, cell_size: Float, reward: Float) -> PyResult<Self> {
        let text = text.get("text")?;
        let (cell_size, reward) = (cell_size.get("cell_size")?, reward.get("reward")?);
        let world = GridWorld::parse(&text)
            .py()?
            .with_cell_size(cell_size)
            .py()?
            .with_reward(reward)
            .py()?;
        Ok(Self {
            inner: Mutex::new(AnyTask::GridWorld {
                world: Box::new(world),
                scene: None,
            }),
            recipe: Recipe::GridWorld {
                text,
                cell_size,
                reward,
            },
        })
    }

    /// Pickling support (``copy.copy`` and ``copy.deepcopy`` use it too): the constructor
    /// call that builds this task again, before its first reset.
    fn __reduce__<'py>(slf: &Bound<'py, Self>) -> PyResult<Bound<'py, PyTuple>> {
        let py = slf.py();
        match &slf.get().recipe {
            Recipe::Spec {
                scene,
                kind,
                params,
            } => {
                let scene = Bound::new(py, PyScene::from(scene.clone()))?;
                let params = params.as_ref().map(|p| p.bind(py).copy()).transpose()?;
                let args = (scene, *kind, params).into_pyobject(py)?;
                PyTuple::new(py, [slf.get_type().into_any(), args.into_any()])
            }
            Recipe::GridWorld {
                text,
                cell_size,
                reward,
            } => {
                let args = (text.as_str(), *cell_size, *reward).into_pyobject(py)?;
                let gridworld = slf.get_type().getattr("gridworld")?;
                PyTuple::new(py, [gridworld, args.into_any()])
            }
        }
    }

    /// ``"gridworld"``, ``"grid"`` or ``"wheels"``.
    #[getter]
    fn kind(&self) -> PyResult<&'static str> {
        Ok(self.lock()?.kind().name())
    }

    /// The factored state space.
    #[getter]
    fn state_space(&self) -> PyResult<PyStateSpace> {
        Ok(PyStateSpace::from(self.lock()?.state_space()))
    }

    /// Number of states.
    #[getter]
    fn n_states(&self) -> PyResult<usize> {
        Ok(self.lock()?.state_space().n_states())
    }

    /// Number of discrete actions.
    #[getter]
    fn n_actions(&self) -> PyResult<usize> {
        Ok(self.lock()?.n_actions())
    }

    /// Starts an episode (all its randomness derives from ``seed``); returns the state.
    fn reset(&self, py: Python<'_>, seed: Seed) -> PyResult<usize> {
        let mut guard = self.lock()?;
        let inner = &mut *guard;
        detach_guarded(py, || inner.reset(seed.0))?.py()
    }

    /// Executes ``action``: ``(next_state, reward, terminated, truncated, collision)``.
    fn step(&self, py: Python<'_>, action: Int) -> PyResult<(usize, f64, bool, bool, bool)> {
        let mut guard = self.lock()?;
        let a = action_index(&action, guard.n_actions())?;
        let t = match &mut *guard {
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
    fn heuristic<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let inner = self.lock()?;
        let mut out = [0.0; 16];
        let n = inner.n_actions();
        if let Some(out) = out.get_mut(..n) {
            inner.heuristic(out);
            return Ok(vector_to_numpy(py, out));
        }
        let mut out = vec![0.0; n];
        inner.heuristic(&mut out);
        Ok(vector_to_numpy(py, &out))
    }

    /// The robot's position ``(x, y)`` in metres.
    #[getter]
    fn position(&self) -> PyResult<(f64, f64)> {
        let [x, y] = self.lock()?.position();
        Ok((x, y))
    }

    /// The robot's pose ``(x, y, theta)`` (metres, radians), or None for the grid world.
    #[getter]
    fn pose(&self) -> PyResult<Option<(f64, f64, f64)>> {
        Ok(self.lock()?.pose().map(|p| (p.x, p.y, p.theta)))
    }

    /// The pose ``(x, y, theta)`` the learner sees: the ``pose_source``'s estimate (the
    /// true pose for ``truth``), or None for the grid world.
    #[getter]
    fn estimated_pose(&self) -> PyResult<Option<(f64, f64, f64)>> {
        Ok(self.lock()?.estimated_pose().map(|p| (p.x, p.y, p.theta)))
    }

    /// The localisation error (metres, estimated to true position) of every step since the
    /// last reset, float64 (steps,); empty for the ``truth`` pose source and the grid world.
    #[getter]
    fn localisation_errors<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray1<f64>>> {
        Ok(vector_to_numpy(py, self.lock()?.localisation_errors()))
    }

    /// The 16 sonar readings (metres, capped at the 1 m range), or None for the grid world.
    fn sonar<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyArray1<f64>>>> {
        Ok(self.lock()?.sonar().map(|s| vector_to_numpy(py, &s)))
    }

    /// The current frame as a (height, width, 3) uint8 array: the scene, the robot with its
    /// sonar cones, and the trajectory since the last reset (the grid world draws the robot's
    /// cell centre, without sonars). ``pixels_per_metre=None`` is 100 px/m, lowered for a
    /// scene too large for a 2^24-pixel image; a number is that exact scale, at most 2000
    /// (``InvalidParameterError`` beyond, or when the image would be too large). ``margin``
    /// is at most 1000 pixels.
    #[pyo3(
        signature = (
            *, pixels_per_metre = None, margin = Int::Value(12), show_cells = Flag::of(true),
            show_start = Flag::of(true)
        ),
        text_signature = "($self, *, pixels_per_metre=None, margin=12, show_cells=True, show_start=True)"
    )]
    fn render<'py>(
        &self,
        py: Python<'py>,
        pixels_per_metre: Option<Float>,
        margin: Int,
        show_cells: Flag,
        show_start: Flag,
    ) -> PyResult<Bound<'py, numpy::PyArray3<u8>>> {
        let image = render_task(&*self.lock()?, |scene| {
            render::options(scene, pixels_per_metre, margin, show_cells, show_start)
        })?;
        render::image_to_numpy(py, image)
    }

    /// The robot's positions since the last reset, a (k, 2) float64 array (metres); the grid
    /// world keeps none (an empty array).
    #[getter]
    fn trajectory<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, numpy::PyArray2<f64>>> {
        let inner = self.lock()?;
        let points = inner.trajectory();
        let flat: Vec<f64> = points.iter().flatten().copied().collect();
        crate::convert::table_to_numpy(py, &flat, points.len(), 2)
    }

    /// What each action does: the move names (E, NE, N, NW, W, SW, S, SE, stay) of the grid
    /// tasks, the (left, right) wheel speeds in rad/s of the wheels task.
    #[getter]
    fn action_names(&self) -> PyResult<Vec<String>> {
        Ok(match &*self.lock()? {
            AnyTask::Wheels(_) => ibsr_sim::WHEELS_ACTIONS
                .iter()
                .map(|(l, r)| format!("wheels({l:+}, {r:+})"))
                .collect(),
            _ => ibsr_sim::GRID_ACTION_NAMES
                .iter()
                .map(|n| n.to_string())
                .collect(),
        })
    }

    /// The scene, or None for a grid world built from text.
    #[getter]
    fn scene(&self) -> PyResult<Option<PyScene>> {
        Ok(self.lock()?.scene().map(|s| PyScene::from(s.clone())))
    }

    /// The optimal route's length: the least number of moves from the start to the goal on
    /// the task's own cell graph (grid: moves whose straight drive between cell centres
    /// leaves the body's half-width clear of every wall; gridworld: its own move rules), or
    /// None when the goal cannot be reached. The wheels task has no cell moves
    /// (``ibsr.InvalidParameterError``). A run's first goal step (0-based) took
    /// ``first_goal_step + 1`` moves.
    fn optimal_moves(&self) -> PyResult<Option<usize>> {
        self.lock()?.optimal_moves().py()
    }

    /// The task's complete configuration as a dict (``{}`` for the grid world).
    #[getter]
    fn config<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        match self.lock()?.config() {
            Some(config) => pythonize::pythonize(py, &config)
                .map_err(|e| new_err(Kind::Ibsr, format!("the task's configuration: {e}"))),
            None => Ok(PyDict::new(py).into_any()),
        }
    }

    fn __repr__(&self) -> String {
        match self.inner.try_lock() {
            Ok(inner) => format!(
                "Task({:?}, states={}, actions={})",
                inner.kind().name(),
                inner.state_space().n_states(),
                inner.n_actions()
            ),
            Err(_) => "Task(<in use by another call>)".to_string(),
        }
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
/// since the last reset (a grid world built from text has no scene and cannot be drawn),
/// with the drawing options `options` makes for the task's scene.
pub fn render_task(
    task: &AnyTask,
    options: impl FnOnce(&Scene) -> PyResult<ibsr_sim::RenderOptions>,
) -> PyResult<ibsr_sim::Image> {
    match task {
        AnyTask::Grid(t) => t.render(&options(t.scene())?).py(),
        AnyTask::Wheels(t) => t.render(&options(t.scene())?).py(),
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
                &options(scene)?,
                Some(ibsr_sim::Pose::new(x, y, 0.0)),
                None,
                &[],
                0.0, // the grid world has no clock: movers where they start
            )
        }
    }
}
