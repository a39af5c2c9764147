//! The task registry: every task ibsr trains on behind one enum ([`AnyTask`], implementing
//! core's [`Env`]), its kinds ([`TaskKind`]), and the spec that builds one from a kind, a
//! scene and configuration overrides ([`TaskSpec`]).
//!
//! ```
//! use ibsr_core::Env;
//! use ibsr_sim::{Scene, TaskKind, TaskSpec};
//!
//! let kind: TaskKind = "wheels".parse()?;
//! let params = serde_json::json!({"step_duration": 0.5});
//! let spec = TaskSpec::new(kind, Scene::builtin("maze4x4")?, Some(params));
//! let mut task = spec.build()?; // a fresh task each call, e.g. one per run
//! assert_eq!((task.kind(), task.n_actions()), (TaskKind::Wheels, 9));
//! task.reset(7)?;
//! assert_eq!(task.config().unwrap()["step_duration"], 0.5);
//! # Ok::<(), ibsr_sim::BuildError>(())
//! ```

use std::fmt;
use std::str::FromStr;

use ibsr_core::gridworld::GridWorld;
use ibsr_core::{Env, StateSpace, Transition};

use std::sync::Arc;

use crate::cells::gridworld_of_cells;
use crate::config::TaskConfig;
use crate::error::SimError;
use crate::grid_task::GridTask;
use crate::pose::Pose;
use crate::robot::N_SONARS;
use crate::scene::Scene;
use crate::statics::SceneStatics;
use crate::wheels_task::WheelsTask;

/// A kind of task, by the name ibsr's Python API and command line use (`"grid"`,
/// `"wheels"`, `"gridworld"`; see [`TaskKind::ALL`]).
///
/// ```
/// use ibsr_sim::TaskKind;
/// assert_eq!("gridworld".parse::<TaskKind>()?, TaskKind::GridWorld);
/// assert_eq!(TaskKind::Grid.to_string(), "grid");
/// let e = "wheelz".parse::<TaskKind>().unwrap_err();
/// assert!(e.to_string().contains(r#"expected one of ["grid", "wheels", "gridworld"]"#));
/// # Ok::<(), ibsr_sim::BuildError>(())
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum TaskKind {
    /// [`GridTask`]: cell moves driven on the physical robot.
    Grid,
    /// [`WheelsTask`]: wheel-speed actions, 1 s steps, 1024 states.
    Wheels,
    /// Core's pure-Rust [`GridWorld`] over the scene's cells (no physics).
    GridWorld,
}

impl TaskKind {
    /// Every kind, in the order the API lists them.
    pub const ALL: [TaskKind; 3] = [TaskKind::Grid, TaskKind::Wheels, TaskKind::GridWorld];

    /// The kind's name.
    pub fn name(self) -> &'static str {
        match self {
            TaskKind::Grid => "grid",
            TaskKind::Wheels => "wheels",
            TaskKind::GridWorld => "gridworld",
        }
    }

    /// Every kind's name, in the order of [`TaskKind::ALL`].
    pub fn names() -> [&'static str; 3] {
        Self::ALL.map(Self::name)
    }
}

impl fmt::Display for TaskKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for TaskKind {
    type Err = BuildError;

    fn from_str(name: &str) -> Result<Self, BuildError> {
        Self::ALL
            .into_iter()
            .find(|k| k.name() == name)
            .ok_or_else(|| BuildError::UnknownKind(name.to_string()))
    }
}

/// Every task ibsr can train on, so that one Python class and one `run_many` cover them all.
#[derive(Debug)]
pub enum AnyTask {
    /// The `grid` task.
    Grid(Box<GridTask>),
    /// The `wheels` task.
    Wheels(Box<WheelsTask>),
    /// Core's grid world, with the scene it was made from, if any.
    GridWorld {
        /// The grid world.
        world: Box<GridWorld>,
        /// The scene whose cells it is (`None` for a grid world parsed from text).
        scene: Option<Box<Scene>>,
    },
}

/// Calls `$body` with `$t` bound to the inner task, whatever the variant.
macro_rules! each_task {
    ($task:expr, $t:ident => $body:expr) => {
        match $task {
            AnyTask::Grid($t) => $body,
            AnyTask::Wheels($t) => $body,
            AnyTask::GridWorld { world: $t, .. } => $body,
        }
    };
}

impl AnyTask {
    /// The task's kind.
    pub fn kind(&self) -> TaskKind {
        match self {
            AnyTask::Grid(_) => TaskKind::Grid,
            AnyTask::Wheels(_) => TaskKind::Wheels,
            AnyTask::GridWorld { .. } => TaskKind::GridWorld,
        }
    }

    /// The scene, if the task has one.
    pub fn scene(&self) -> Option<&Scene> {
        match self {
            AnyTask::Grid(t) => Some(t.scene()),
            AnyTask::Wheels(t) => Some(t.scene()),
            AnyTask::GridWorld { scene, .. } => scene.as_deref(),
        }
    }

    /// The robot's pose `(x, y, θ)` for the physical tasks.
    pub fn pose(&self) -> Option<Pose> {
        match self {
            AnyTask::Grid(t) => Some(t.pose()),
            AnyTask::Wheels(t) => Some(t.pose()),
            AnyTask::GridWorld { .. } => None,
        }
    }

    /// The pose the learner sees (the `pose_source`'s estimate) for the physical tasks.
    pub fn estimated_pose(&self) -> Option<Pose> {
        match self {
            AnyTask::Grid(t) => Some(t.estimated_pose()),
            AnyTask::Wheels(t) => Some(t.estimated_pose()),
            AnyTask::GridWorld { .. } => None,
        }
    }

    /// The localisation error (m) of every step since the last reset; empty for the `truth`
    /// pose source and the grid world.
    pub fn localisation_errors(&self) -> &[f64] {
        match self {
            AnyTask::Grid(t) => t.localisation_errors(),
            AnyTask::Wheels(t) => t.localisation_errors(),
            AnyTask::GridWorld { .. } => &[],
        }
    }

    /// The 16 sonar readings (m) for the physical tasks.
    pub fn sonar(&self) -> Option<[f64; N_SONARS]> {
        match self {
            AnyTask::Grid(t) => Some(t.sonar()),
            AnyTask::Wheels(t) => Some(t.sonar()),
            AnyTask::GridWorld { .. } => None,
        }
    }

    /// The robot's positions since the last reset (none for the grid world, which keeps no
    /// trajectory).
    pub fn trajectory(&self) -> &[[f64; 2]] {
        match self {
            AnyTask::Grid(t) => t.trajectory(),
            AnyTask::Wheels(t) => t.trajectory(),
            AnyTask::GridWorld { .. } => &[],
        }
    }

    /// The optimal route's length, in moves, on the task's own cell graph
    /// ([`GridTask::optimal_moves`], [`GridWorld::optimal_moves`]); `Ok(None)` when the goal
    /// cannot be reached. The wheels task has no cell moves: an
    /// [`crate::SimError::InvalidParameter`] naming the task.
    ///
    /// ```
    /// use ibsr_sim::{Scene, TaskKind, TaskSpec};
    /// let maze = Scene::builtin("maze4x4")?;
    /// let grid = TaskSpec::new(TaskKind::Grid, maze.clone(), None).build()?;
    /// assert_eq!(grid.optimal_moves()?, Some(7));
    /// let wheels = TaskSpec::new(TaskKind::Wheels, maze, None).build()?;
    /// assert!(wheels.optimal_moves().is_err());
    /// # Ok::<(), Box<dyn std::error::Error>>(())
    /// ```
    pub fn optimal_moves(&self) -> crate::error::Result<Option<usize>> {
        match self {
            AnyTask::Grid(t) => Ok(t.optimal_moves()),
            AnyTask::GridWorld { world, .. } => Ok(world.optimal_moves()),
            AnyTask::Wheels(_) => Err(crate::SimError::invalid(
                "task",
                "\"wheels\"",
                "has no cell moves, so no optimal route (the grid and gridworld tasks have)",
            )),
        }
    }

    /// The task's complete configuration as a JSON-like value (`None` for the grid world,
    /// which has none).
    pub fn config(&self) -> Option<serde_json::Value> {
        // Serialising plain numbers, strings and lists into a value cannot fail.
        match self {
            AnyTask::Grid(t) => serde_json::to_value(t.config()).ok(),
            AnyTask::Wheels(t) => serde_json::to_value(t.config()).ok(),
            AnyTask::GridWorld { .. } => None,
        }
    }
}

impl Env for AnyTask {
    fn state_space(&self) -> &StateSpace {
        each_task!(self, t => t.state_space())
    }

    fn n_actions(&self) -> usize {
        each_task!(self, t => t.n_actions())
    }

    fn reset(&mut self, seed: u64) -> ibsr_core::Result<usize> {
        each_task!(self, t => t.reset(seed))
    }

    fn step(&mut self, action: usize) -> ibsr_core::Result<Transition> {
        each_task!(self, t => t.step(action))
    }

    fn heuristic(&self, out: &mut [f64]) {
        each_task!(self, t => t.heuristic(out))
    }

    fn position(&self) -> [f64; 2] {
        each_task!(self, t => t.position())
    }

    fn localisation_error(&self) -> Option<f64> {
        each_task!(self, t => t.localisation_error())
    }
}

/// What builds a task: its kind, its scene, and its configuration overrides (a JSON-like
/// object of the task's configuration fields; unknown fields are errors).
///
/// Experiments build one fresh task per run from the same spec, on worker threads. The
/// scene's static parts (its cells, its walls and, for the `mcl` pose source, the filter's
/// map) are built by the first task that needs them
/// and shared by every later task of the spec and of its clones (docs/design.md §8): each
/// task is still the one its own constructor (e.g. [`GridTask::new`]) would build.
#[derive(Debug, Clone)]
pub struct TaskSpec {
    kind: TaskKind,
    scene: Scene,
    params: Option<serde_json::Value>,
    statics: Arc<SceneStatics>,
}

/// Why a spec cannot build its task.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum BuildError {
    /// The kind is not one of [`TaskKind::names`].
    #[error("unknown task `{0}`: expected one of {names:?}", names = TaskKind::names())]
    UnknownKind(String),
    /// The grid world takes no configuration (the overrides given, as JSON).
    #[error(
        "the gridworld task takes no parameters (got {0}); its cells, start and goal come from \
         the scene"
    )]
    GridWorldParams(String),
    /// The simulator rejected the scene or the configuration.
    #[error(transparent)]
    Sim(#[from] SimError),
    /// Core rejected the grid world.
    #[error(transparent)]
    Core(#[from] ibsr_core::Error),
}

impl TaskSpec {
    /// A spec (not yet checked: [`TaskSpec::build`] once to check it). `params` of `None`
    /// keeps every default.
    pub fn new(kind: TaskKind, scene: Scene, params: Option<serde_json::Value>) -> Self {
        TaskSpec {
            kind,
            scene,
            params,
            statics: Arc::default(),
        }
    }

    /// The kind of task the spec builds.
    pub fn kind(&self) -> TaskKind {
        self.kind
    }

    /// The scene the tasks are built in.
    pub fn scene(&self) -> &Scene {
        &self.scene
    }

    /// Builds a fresh task.
    pub fn build(&self) -> Result<AnyTask, BuildError> {
        Ok(match self.kind {
            TaskKind::Grid => {
                let config = self.config()?;
                AnyTask::Grid(Box::new(GridTask::with_statics(
                    self.scene.clone(),
                    config,
                    &self.statics,
                )?))
            }
            TaskKind::Wheels => {
                let config = self.config()?;
                AnyTask::Wheels(Box::new(WheelsTask::with_statics(
                    self.scene.clone(),
                    config,
                    &self.statics,
                )?))
            }
            TaskKind::GridWorld => {
                if let Some(p) = &self.params {
                    return Err(BuildError::GridWorldParams(p.to_string()));
                }
                AnyTask::GridWorld {
                    world: Box::new(gridworld_of_cells(
                        &self.scene,
                        &self.statics.cells(&self.scene),
                    )?),
                    scene: Some(Box::new(self.scene.clone())),
                }
            }
        })
    }

    /// The task configuration: the defaults with the overrides on top.
    fn config<T: TaskConfig>(&self) -> Result<T, SimError> {
        self.params.as_ref().map_or(Ok(T::default()), T::from_value)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_kind_round_trips_through_its_name() {
        for kind in TaskKind::ALL {
            assert_eq!(kind.to_string().parse::<TaskKind>().ok(), Some(kind));
        }
        assert_eq!(TaskKind::names(), ["grid", "wheels", "gridworld"]);
        assert!(matches!(
            "Grid".parse::<TaskKind>(),
            Err(BuildError::UnknownKind(k)) if k == "Grid"
        ));
    }

    #[test]
    fn the_grid_world_takes_no_parameters_and_bad_overrides_are_config_errors() {
        let scene = Scene::builtin("maze4x4").unwrap();
        let params = Some(serde_json::json!({"alpha": 1}));
        let e = TaskSpec::new(TaskKind::GridWorld, scene.clone(), params)
            .build()
            .unwrap_err();
        assert_eq!(
            e.to_string(),
            "the gridworld task takes no parameters (got {\"alpha\":1}); its cells, start and \
             goal come from the scene"
        );
        let typo = Some(serde_json::json!({"step_duraton": 2.0}));
        let e = TaskSpec::new(TaskKind::Wheels, scene.clone(), typo)
            .build()
            .unwrap_err();
        assert!(
            matches!(&e, BuildError::Sim(SimError::Config { what: "wheels task", message })
                if message.contains("step_duraton")),
            "{e}"
        );
        let bad = Some(serde_json::json!({"move_time_limit": -1.0}));
        let e = TaskSpec::new(TaskKind::Grid, scene, bad)
            .build()
            .unwrap_err();
        assert!(
            matches!(&e, BuildError::Sim(SimError::InvalidParameter { name, .. })
                if name == "move_time_limit"),
            "{e}"
        );
    }

    #[test]
    fn each_kind_builds_its_task_on_the_spec_scene() {
        let scene = Scene::builtin("scatter6x6").unwrap();
        let (nx, ny) = scene.grid_shape();
        for (kind, n_states) in [
            (TaskKind::Grid, nx * ny),
            (TaskKind::Wheels, 4 * 4 * 8 * 8),
            (TaskKind::GridWorld, nx * ny),
        ] {
            let task = TaskSpec::new(kind, scene.clone(), None).build().unwrap();
            assert_eq!(task.kind(), kind);
            assert_eq!(task.state_space().n_states(), n_states, "{kind}");
            assert_eq!(task.scene(), Some(&scene));
            assert_eq!(task.config().is_some(), kind != TaskKind::GridWorld);
        }
    }

    /// Steps `task` through `episodes` episodes of a fixed action stream; returns every
    /// transition and pose, bit for bit.
    fn trace(task: &mut AnyTask, episodes: u64) -> Vec<(usize, u64, bool, [u64; 3])> {
        let mut out = Vec::new();
        for episode in 0..episodes {
            task.reset(episode).unwrap();
            for k in 0..12 {
                let t = task
                    .step((k * 5 + episode as usize) % task.n_actions())
                    .unwrap();
                let p = task.pose().unwrap_or(Pose::new(0.0, 0.0, 0.0));
                let pose = [p.x.to_bits(), p.y.to_bits(), p.theta.to_bits()];
                out.push((t.next_state, t.reward.to_bits(), t.terminated, pose));
            }
        }
        out
    }

    #[test]
    fn tasks_of_one_spec_share_the_scene_statics_and_behave_as_fresh_tasks() {
        let scene = Scene::builtin("scatter6x6").unwrap();
        for kind in TaskKind::ALL {
            let spec = TaskSpec::new(kind, scene.clone(), None);
            let first = spec.build().unwrap();
            let clone = spec.clone();
            let mut again = clone.build().unwrap();
            match (&first, &again) {
                (AnyTask::Grid(a), AnyTask::Grid(b)) => {
                    assert!(std::ptr::eq(a.cells(), b.cells()));
                    assert!(std::ptr::eq(
                        a.world().targets().as_ptr(),
                        b.world().targets().as_ptr()
                    ));
                }
                (AnyTask::Wheels(a), AnyTask::Wheels(b)) => assert!(std::ptr::eq(
                    a.world().targets().as_ptr(),
                    b.world().targets().as_ptr()
                )),
                (AnyTask::GridWorld { .. }, AnyTask::GridWorld { .. }) => {}
                _ => panic!("{kind}: the spec built two kinds"),
            }
            // Against tasks built from scratch by their own constructors.
            let mut fresh = match kind {
                TaskKind::Grid => AnyTask::Grid(Box::new(
                    GridTask::new(scene.clone(), Default::default()).unwrap(),
                )),
                TaskKind::Wheels => AnyTask::Wheels(Box::new(
                    WheelsTask::new(scene.clone(), Default::default()).unwrap(),
                )),
                TaskKind::GridWorld => AnyTask::GridWorld {
                    world: Box::new(crate::cells::gridworld_of_scene(&scene).unwrap()),
                    scene: None,
                },
            };
            assert_eq!(trace(&mut again, 3), trace(&mut fresh, 3), "{kind}");
        }
    }

    /// [`trace`] plus every step's estimated pose and localisation error, bit for bit.
    fn trace_estimates(task: &mut AnyTask, episodes: u64) -> Vec<(u64, [u64; 3], u64)> {
        let mut out = Vec::new();
        for episode in 0..episodes {
            task.reset(episode).unwrap();
            for k in 0..12 {
                let t = task
                    .step((k * 5 + episode as usize) % task.n_actions())
                    .unwrap();
                let (estimate, error) = match task {
                    AnyTask::Grid(g) => (g.estimated_pose(), g.localisation_errors()),
                    AnyTask::Wheels(w) => (w.estimated_pose(), w.localisation_errors()),
                    AnyTask::GridWorld { .. } => panic!("no pose source"),
                };
                let e = [estimate.x, estimate.y, estimate.theta].map(f64::to_bits);
                out.push((t.reward.to_bits(), e, error.last().unwrap().to_bits()));
            }
        }
        out
    }

    #[test]
    fn mcl_tasks_of_one_spec_share_the_filter_map_and_behave_as_fresh_tasks() {
        let scene = Scene::builtin("maze4x4").unwrap();
        let params = serde_json::json!({
            "pose_source": "mcl",
            "odometry": {"alpha": [0.05, 0.05, 0.05, 0.02]},
            "mcl": {"particles": 200},
        });
        for kind in [TaskKind::Grid, TaskKind::Wheels] {
            let spec = TaskSpec::new(kind, scene.clone(), Some(params.clone()));
            let first = spec.build().unwrap();
            let mut again = spec.clone().build().unwrap();
            let (mut fresh, a, b) = match (&first, &again) {
                (AnyTask::Grid(a), AnyTask::Grid(b)) => (
                    AnyTask::Grid(Box::new(
                        GridTask::new(
                            scene.clone(),
                            crate::GridTaskConfig::from_value(&params).unwrap(),
                        )
                        .unwrap(),
                    )),
                    a.mcl().unwrap(),
                    b.mcl().unwrap(),
                ),
                (AnyTask::Wheels(a), AnyTask::Wheels(b)) => (
                    AnyTask::Wheels(Box::new(
                        WheelsTask::new(
                            scene.clone(),
                            crate::WheelsTaskConfig::from_value(&params).unwrap(),
                        )
                        .unwrap(),
                    )),
                    a.mcl().unwrap(),
                    b.mcl().unwrap(),
                ),
                _ => panic!("{kind}: the spec built two kinds"),
            };
            // One map, shared: the tasks hold the same allocation, not equal copies.
            assert!(std::sync::Arc::ptr_eq(a.map(), b.map()), "{kind}");
            let own = match &fresh {
                AnyTask::Grid(g) => std::sync::Arc::clone(g.mcl().unwrap().map()),
                AnyTask::Wheels(w) => std::sync::Arc::clone(w.mcl().unwrap().map()),
                AnyTask::GridWorld { .. } => unreachable!(),
            };
            assert!(!std::sync::Arc::ptr_eq(a.map(), &own), "{kind}");
            assert_eq!(
                **a.map(),
                *own,
                "{kind}: the shared map is the one built fresh"
            );
            // The filter drives the learner's state: a fresh task, with its own map, replays
            // the shared one bit for bit, estimates and errors included.
            let shared = trace_estimates(&mut again, 3);
            assert_eq!(shared, trace_estimates(&mut fresh, 3), "{kind}");
            assert!(
                shared.iter().any(|(_, _, e)| f64::from_bits(*e) > 0.0),
                "{kind}"
            );
        }
    }

    #[test]
    fn a_spec_whose_mcl_map_cannot_be_built_fails_every_build_naming_the_field() {
        let scene = Scene::builtin("maze4x4").unwrap();
        let params = serde_json::json!({"pose_source": "mcl", "mcl": {"free_clearance": 50.0}});
        let spec = TaskSpec::new(TaskKind::Grid, scene, Some(params));
        for _ in 0..2 {
            let e = spec.build().unwrap_err();
            assert!(
                matches!(&e, BuildError::Sim(SimError::InvalidParameter { name, .. })
                    if name == "mcl.free_clearance"),
                "{e}"
            );
        }
    }
}
