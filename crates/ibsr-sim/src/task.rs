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

use crate::cells::gridworld_of_scene;
use crate::config::TaskConfig;
use crate::error::SimError;
use crate::grid_task::GridTask;
use crate::pose::Pose;
use crate::robot::N_SONARS;
use crate::scene::Scene;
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
}

/// What builds a task: its kind, its scene, and its configuration overrides (a JSON-like
/// object of the task's configuration fields; unknown fields are errors).
///
/// Experiments build one fresh task per run from the same spec, on worker threads.
#[derive(Debug, Clone)]
pub struct TaskSpec {
    kind: TaskKind,
    scene: Scene,
    params: Option<serde_json::Value>,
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
                AnyTask::Grid(Box::new(GridTask::new(self.scene.clone(), config)?))
            }
            TaskKind::Wheels => {
                let config = self.config()?;
                AnyTask::Wheels(Box::new(WheelsTask::new(self.scene.clone(), config)?))
            }
            TaskKind::GridWorld => {
                if let Some(p) = &self.params {
                    return Err(BuildError::GridWorldParams(p.to_string()));
                }
                AnyTask::GridWorld {
                    world: Box::new(gridworld_of_scene(&self.scene)?),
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
}
