//! Every task ibsr trains on, behind one enum (`AnyTask`, implementing core's `Env`), and the
//! spec that builds one from a kind, a scene and configuration overrides.

use ibsr_core::gridworld::GridWorld;
use ibsr_core::{Env, StateSpace, Transition};
use ibsr_sim::{CellGrid, GridTask, GridTaskConfig, Scene, WheelsTask, WheelsTaskConfig};

/// The task kinds, as Python names them.
pub const TASK_KINDS: [&str; 3] = ["grid", "wheels", "gridworld"];

/// Every task ibsr can train on, so one Python class and one `run_many` cover them all.
#[derive(Debug)]
pub enum AnyTask {
    /// Sim's `grid` task: cell moves driven on the physical robot.
    Grid(Box<GridTask>),
    /// Sim's `wheels` task: wheel-speed actions, 1 s steps, 1024 states.
    Wheels(Box<WheelsTask>),
    /// Core's pure-Rust grid world (no physics), with the scene it was made from, if any.
    World {
        /// The grid world.
        world: Box<GridWorld>,
        /// The scene whose cells it is.
        scene: Option<Box<Scene>>,
    },
}

/// Calls `$body` with `$t` bound to the inner task, whatever the variant.
macro_rules! each_task {
    ($task:expr, $t:ident => $body:expr) => {
        match $task {
            AnyTask::Grid($t) => $body,
            AnyTask::Wheels($t) => $body,
            AnyTask::World { world: $t, .. } => $body,
        }
    };
}

impl AnyTask {
    /// The kind's Python name.
    pub fn kind(&self) -> &'static str {
        match self {
            AnyTask::Grid(_) => "grid",
            AnyTask::Wheels(_) => "wheels",
            AnyTask::World { .. } => "gridworld",
        }
    }

    /// The scene, if the task has one.
    pub fn scene(&self) -> Option<&Scene> {
        match self {
            AnyTask::Grid(t) => Some(t.scene()),
            AnyTask::Wheels(t) => Some(t.scene()),
            AnyTask::World { scene, .. } => scene.as_deref(),
        }
    }

    /// The robot's pose `(x, y, θ)` for the physical tasks.
    pub fn pose(&self) -> Option<ibsr_sim::Pose> {
        match self {
            AnyTask::Grid(t) => Some(t.pose()),
            AnyTask::Wheels(t) => Some(t.pose()),
            AnyTask::World { .. } => None,
        }
    }

    /// The 16 sonar readings (m) for the physical tasks.
    pub fn sonar(&self) -> Option<[f64; ibsr_sim::robot::N_SONARS]> {
        match self {
            AnyTask::Grid(t) => Some(t.sonar()),
            AnyTask::Wheels(t) => Some(t.sonar()),
            AnyTask::World { .. } => None,
        }
    }

    /// The task's configuration as JSON (`None` for the grid world, which has none).
    pub fn config_json(&self) -> Option<String> {
        match self {
            AnyTask::Grid(t) => Some(t.config().to_json()),
            AnyTask::Wheels(t) => Some(t.config().to_json()),
            AnyTask::World { .. } => None,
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

/// What builds a task: its kind, its scene, and its configuration overrides (JSON).
///
/// `run_experiment` builds one fresh task per run from the same spec, on worker threads.
#[derive(Debug, Clone)]
pub struct TaskSpec {
    kind: String,
    scene: Scene,
    params: Option<String>,
}

/// Why a spec cannot build its task.
#[derive(Debug)]
pub enum BuildError {
    /// The kind is not one of [`TASK_KINDS`].
    UnknownKind(String),
    /// The grid world takes no configuration.
    GridWorldParams(String),
    /// The simulator rejected the scene or the configuration.
    Sim(ibsr_sim::SimError),
    /// Core rejected the grid world.
    Core(ibsr_core::Error),
}

impl std::fmt::Display for BuildError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            BuildError::UnknownKind(k) => {
                write!(f, "unknown task `{k}`: expected one of {TASK_KINDS:?}")
            }
            BuildError::GridWorldParams(p) => write!(
                f,
                "the gridworld task takes no parameters (got {p}); its cells, start and goal \
                 come from the scene"
            ),
            BuildError::Sim(e) => e.fmt(f),
            BuildError::Core(e) => e.fmt(f),
        }
    }
}

impl TaskSpec {
    /// A spec (not yet checked: [`TaskSpec::build`] once to check it).
    pub fn new(kind: &str, scene: Scene, params: Option<String>) -> Self {
        TaskSpec {
            kind: kind.to_string(),
            scene,
            params,
        }
    }

    /// Builds a fresh task.
    pub fn build(&self) -> Result<AnyTask, BuildError> {
        let params = self.params.as_deref().unwrap_or("{}");
        match self.kind.as_str() {
            "grid" => {
                let config = GridTaskConfig::from_json(params).map_err(BuildError::Sim)?;
                GridTask::new(self.scene.clone(), config)
                    .map(|t| AnyTask::Grid(Box::new(t)))
                    .map_err(BuildError::Sim)
            }
            "wheels" => {
                let config = WheelsTaskConfig::from_json(params).map_err(BuildError::Sim)?;
                WheelsTask::new(self.scene.clone(), config)
                    .map(|t| AnyTask::Wheels(Box::new(t)))
                    .map_err(BuildError::Sim)
            }
            "gridworld" => {
                if let Some(p) = &self.params {
                    return Err(BuildError::GridWorldParams(p.clone()));
                }
                let world = gridworld_of_scene(&self.scene).map_err(BuildError::Core)?;
                Ok(AnyTask::World {
                    world: Box::new(world),
                    scene: Some(Box::new(self.scene.clone())),
                })
            }
            other => Err(BuildError::UnknownKind(other.to_string())),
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
