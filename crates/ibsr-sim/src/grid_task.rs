//! The `grid` task (the paper's §2.3 and §V, docs/design.md §6): cells, 9 compass moves, each
//! executed by a wheel-speed controller on the physical robot.

use std::sync::Arc;

use ibsr_core::{Discretiser, Env, StateSpace, Transition};
use serde::{Deserialize, Serialize};

use crate::cells::{CellGrid, MOVES};
use crate::config::TaskConfig;
use crate::error::{Result, SimError, check_positive, check_substeps};
use crate::localisation::MclConfig;
use crate::nav::{Navigation, front_groups, heading_sector};
use crate::odometry::OdometryNoise;
use crate::pose::{Pose, wrap_angle};
use crate::pose_source::{LocalisationConfig, PoseSource};
use crate::reward::RewardConfig;
use crate::robot::{MAX_WHEEL_SPEED, WHEEL_BASE, WHEEL_RADIUS, WheelSpeeds};
use crate::scene::Scene;
use crate::sonar::SonarNoise;
use crate::statics::SceneStatics;
use crate::world::PhysicsConfig;

/// The clearance (m) a move of the optimal route needs on both sides
/// ([`GridTask::optimal_moves`]): half the robot's body width.
pub const ROUTE_CLEARANCE: f64 = crate::robot::BODY_WIDTH / 2.0;

/// Names of the grid task's actions, in index order.
pub const GRID_ACTION_NAMES: [&str; 9] = ibsr_core::moves::MOVE_NAMES;

/// Which positions of the robot count as being at the goal (docs/design.md §12.1).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum GoalRegion {
    /// Within the goal radius of the goal point (the scene's, or `goal_radius`): with the
    /// paper scenes' 0.5 m radius and 0.5 m cells, the goal cell and parts of its neighbours.
    #[default]
    Radius,
    /// Exactly the cell that holds the goal point: the robot's reference point is in it.
    Cell,
}

/// Configuration of the [`GridTask`]. `Default` = the values used for the paper's experiment.
/// Deserialises from JSON or TOML with unknown keys rejected and missing keys defaulted.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct GridTaskConfig {
    /// Physics sub-step and solver (default sub-step 0.1 s: the controller never asks for
    /// more than one sub-step's worth of turn or travel, so it is exact at that rate).
    pub physics: PhysicsConfig,
    /// The reward scheme.
    pub reward: RewardConfig,
    /// Goal radius (m); `None` = the scene's. Only with `goal_region = radius`.
    pub goal_radius: Option<f64>,
    /// Which positions count as the goal.
    pub goal_region: GoalRegion,
    /// Simulated time a move may take before it is cut short (s).
    pub move_time_limit: f64,
    /// Simulated time the `stay` action waits (s).
    pub stay_duration: f64,
    /// The controller's top wheel speed (rad/s, ≤ 12.3).
    pub max_wheel_speed: f64,
    /// A move ends when the robot's reference point is this close to the target centre (m).
    pub position_tolerance: f64,
    /// Turn on the spot while the heading error exceeds this (degrees), then drive.
    pub turn_threshold_deg: f64,
    /// Heading gain of the controller (rad/s per rad).
    pub heading_gain: f64,
    /// Speed gain of the controller (m/s per m of remaining distance).
    pub speed_gain: f64,
    /// A move blocked by a wall ends after this long without progress (s).
    pub stall_time: f64,
    /// Extra state input: the heading sector among this many (0 = no heading input).
    pub heading_sectors: usize,
    /// Extra state inputs: the three front sonar groups discretised by these interval
    /// values (empty = no sonar inputs).
    pub sonar_bounds: Vec<f64>,
    /// Sonar noise (off by default).
    pub noise: SonarNoise,
    /// Which pose the learner sees (default the truth; docs/design.md §6.2).
    pub pose_source: PoseSource,
    /// The wheel odometry's noise (the motion model's α1..α4; off by default), used by the
    /// `odometry` and `mcl` pose sources.
    pub odometry: OdometryNoise,
    /// The filter of the `mcl` pose source.
    pub mcl: MclConfig,
}

impl Default for GridTaskConfig {
    fn default() -> Self {
        GridTaskConfig {
            // 0.1 s sub-steps: the controller is exact at that rate (it never asks for more
            // than one sub-step's worth of turn or travel) and a move costs half the physics.
            physics: PhysicsConfig {
                dt: 0.1,
                ..PhysicsConfig::default()
            },
            reward: RewardConfig::default(),
            goal_radius: None,
            goal_region: GoalRegion::Radius,
            move_time_limit: 4.0,
            stay_duration: 0.5,
            max_wheel_speed: 8.0,
            position_tolerance: 0.03,
            turn_threshold_deg: 15.0,
            heading_gain: 6.0,
            speed_gain: 5.0,
            stall_time: 0.3,
            heading_sectors: 0,
            sonar_bounds: Vec::new(),
            noise: SonarNoise::default(),
            pose_source: PoseSource::default(),
            odometry: OdometryNoise::default(),
            mcl: MclConfig::default(),
        }
    }
}

impl TaskConfig for GridTaskConfig {
    const WHAT: &'static str = "grid task";
}

impl GridTaskConfig {
    /// Checks every parameter.
    pub fn validate(&self) -> Result<()> {
        check_positive("move_time_limit", self.move_time_limit)?;
        crate::error::check_non_negative("stay_duration", self.stay_duration)?;
        check_positive("max_wheel_speed", self.max_wheel_speed)?;
        if self.max_wheel_speed > MAX_WHEEL_SPEED {
            return Err(SimError::invalid(
                "max_wheel_speed",
                self.max_wheel_speed,
                "must not exceed the Pioneer's 12.3 rad/s",
            ));
        }
        check_positive("position_tolerance", self.position_tolerance)?;
        check_positive("turn_threshold_deg", self.turn_threshold_deg)?;
        check_positive("heading_gain", self.heading_gain)?;
        check_positive("speed_gain", self.speed_gain)?;
        check_positive("stall_time", self.stall_time)?;
        self.physics.validate()?;
        let dt = self.physics.dt;
        check_substeps("move_time_limit", self.move_time_limit, dt)?;
        check_substeps("stay_duration", self.stay_duration, dt)?;
        check_substeps("stall_time", self.stall_time, dt)?;
        if self.heading_sectors == 1 || self.heading_sectors > 360 {
            return Err(SimError::invalid(
                "heading_sectors",
                self.heading_sectors,
                "must be 0 (off) or in 2..=360",
            ));
        }
        Discretiser::new(self.sonar_bounds.clone()).map_err(SimError::from)?;
        if let (Some(r), GoalRegion::Cell) = (self.goal_radius, self.goal_region) {
            return Err(SimError::invalid(
                "goal_radius",
                r,
                "applies to goal_region = \"radius\" only (the goal region is the goal cell)",
            ));
        }
        self.localisation().validate()
    }

    /// The pose source with its odometry and filter parameters.
    pub(crate) fn localisation(&self) -> LocalisationConfig {
        LocalisationConfig::of(self.pose_source, self.odometry, self.mcl)
    }
}

/// The `grid` task: the floor is a grid of `cell_size` cells; actions are the 9 moves E, NE,
/// N, NW, W, SW, S, SE, stay ([`GRID_ACTION_NAMES`]).
///
/// A move drives the physical robot from where it is towards the centre of the neighbouring
/// cell of its current cell: it turns on the spot until it faces the target, then drives with
/// a proportional controller, and ends at the target, when blocked by a wall for
/// `stall_time`, or after `move_time_limit`. A move out of the grid drives into the boundary
/// wall. The state is the cell `(x, y)` of the robot's reference point (mixed-radix, x
/// fastest), then, if configured, its heading sector and the three front sonar groups'
/// levels. `I(s'_a)` is the distance from the target cell's centre to the goal.
///
/// ```
/// use ibsr_core::Env;
/// use ibsr_sim::{GridTask, GridTaskConfig, Scene};
/// let mut task = GridTask::new(Scene::builtin("maze4x4")?, GridTaskConfig::default())?;
/// let s0 = task.reset(1)?;
/// assert_eq!(task.state_space().n_states(), 64);
/// assert_eq!(task.cell(), (1, 1));
/// let t = task.step(0)?; // east
/// assert_eq!(task.cell(), (2, 1));
/// assert_eq!(t.next_state, s0 + 1);
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
#[derive(Debug)]
pub struct GridTask {
    nav: Navigation,
    config: GridTaskConfig,
    cells: Arc<CellGrid>,
    space: StateSpace,
    sonar_levels: Discretiser,
}

impl GridTask {
    /// A grid task in `scene`.
    pub fn new(scene: Scene, config: GridTaskConfig) -> Result<Self> {
        Self::with_statics(scene, config, &SceneStatics::default())
    }

    /// A grid task in `scene` whose cells, walls and MCL map come from `statics` (the
    /// scene's, shared with other tasks in it).
    pub(crate) fn with_statics(
        scene: Scene,
        config: GridTaskConfig,
        statics: &SceneStatics,
    ) -> Result<Self> {
        config.validate()?;
        let cells = statics.cells(&scene);
        let (nx, ny) = cells.shape();
        let mut sizes = vec![nx, ny];
        if config.heading_sectors > 0 {
            sizes.push(config.heading_sectors);
        }
        let sonar_levels = Discretiser::new(config.sonar_bounds.clone())?;
        if !config.sonar_bounds.is_empty() {
            sizes.extend([sonar_levels.n_levels(); 3]);
        }
        let space = StateSpace::new(sizes)?;
        let nav = Navigation::new(
            scene,
            statics,
            config.physics,
            config.reward,
            config.noise,
            config.goal_radius,
            &config.localisation(),
        )?;
        Ok(GridTask {
            nav,
            config,
            cells,
            space,
            sonar_levels,
        })
    }

    crate::nav::robot_accessors!();

    /// The configuration.
    pub fn config(&self) -> &GridTaskConfig {
        &self.config
    }

    /// The cells.
    pub fn cells(&self) -> &CellGrid {
        &self.cells
    }

    /// The cell of the robot's reference point.
    pub fn cell(&self) -> (usize, usize) {
        self.cells.cell_of(self.pose().position())
    }

    /// The cell of the estimated position (the state's cell; [`GridTask::cell`] for the
    /// `truth` pose source).
    pub fn estimated_cell(&self) -> (usize, usize) {
        self.cells.cell_of(self.estimated_pose().position())
    }

    /// The cell that holds the scene's goal point.
    pub fn goal_cell(&self) -> (usize, usize) {
        self.cells.cell_of(self.scene().goal_position())
    }

    /// The optimal route's length: the least number of moves from the start cell to a cell
    /// whose centre is at the goal ([`GridTask::is_goal_position`]), on this task's own cell
    /// graph (docs/design.md §12.1). A move is in the graph when the robot's body, seen as a
    /// disk of its half-width ([`ROUTE_CLEARANCE`]), can slide from the centre of its cell
    /// to the centre of the target cell without touching a collider (boundary walls
    /// included): the straight line the controller drives, with the body's sides clear. A
    /// move that passes this test may still graze a wall with the body's front or back when
    /// the robot turns, so the count is a lower bound on what the controller needs, not a
    /// route it is guaranteed to drive. `None`: no such route.
    ///
    /// ```
    /// use ibsr_sim::{GridTask, GridTaskConfig, Scene};
    /// let task = GridTask::new(Scene::builtin("maze4x4")?, GridTaskConfig::default())?;
    /// assert_eq!(task.optimal_moves(), Some(7));
    /// # Ok::<(), Box<dyn std::error::Error>>(())
    /// ```
    pub fn optimal_moves(&self) -> Option<usize> {
        let colliders = self.scene().colliders();
        let (nx, ny) = self.cells.shape();
        let (si, sj) = self.cells.cell_of(self.scene().start_pose().position());
        let centre = |c: [usize; 2]| self.cells.centre(c[0], c[1]);
        ibsr_core::moves::shortest_moves(
            nx,
            ny,
            [si, sj],
            |c| self.is_goal_position(centre(c)),
            |c, (dx, dy)| {
                let to = [(c[0] as i64 + dx) as usize, (c[1] as i64 + dy) as usize];
                crate::passability::segment_is_clear(
                    &colliders,
                    centre(c),
                    centre(to),
                    ROUTE_CLEARANCE,
                )
            },
        )
    }

    /// Whether a robot with its reference point at `p` is at the goal, by the configured
    /// [`GoalRegion`].
    pub fn is_goal_position(&self, p: [f64; 2]) -> bool {
        match self.config.goal_region {
            GoalRegion::Radius => self.nav.distance_to_goal(p) <= self.nav.goal_radius(),
            GoalRegion::Cell => self.cells.cell_of(p) == self.goal_cell(),
        }
    }

    /// The current state index (from the estimated pose).
    pub fn state(&self) -> usize {
        let (i, j) = self.estimated_cell();
        let (nx, ny) = self.cells.shape();
        let mut s = i + nx * j;
        let mut stride = nx * ny;
        if self.config.heading_sectors > 0 {
            s += stride * heading_sector(self.estimated_pose().theta, self.config.heading_sectors);
            stride *= self.config.heading_sectors;
        }
        if !self.config.sonar_bounds.is_empty() {
            let k = self.sonar_levels.n_levels();
            for g in front_groups(self.nav.sonar()) {
                s += stride * self.sonar_levels.level(g);
                stride *= k;
            }
        }
        s
    }

    /// The centre of the cell move `action` aims at from the estimated cell (off-grid targets
    /// lie beyond the boundary, where the wall stops the robot), in the estimated frame.
    fn target(&self, action: usize) -> [f64; 2] {
        let (i, j) = self.estimated_cell();
        let (dx, dy) = MOVES[action];
        let c = self.cells.cell_size();
        [
            (i as f64 + 0.5 + dx as f64) * c,
            (j as f64 + 0.5 + dy as f64) * c,
        ]
    }

    fn run_move(&mut self, action: usize) -> bool {
        let dt = self.nav.physics().dt;
        if MOVES[action] == (0, 0) {
            let n = (self.config.stay_duration / dt).round() as usize;
            return self.nav.drive(n, |_, _, _| Some(WheelSpeeds::default()));
        }
        // The controller steers by the true pose towards where the robot believes the target
        // is: with a localisation error it drives to the wrong place, as a real robot would.
        let target = self.nav.estimated_to_world(self.target(action));
        let cfg = &self.config;
        let max_substeps = (cfg.move_time_limit / dt).ceil() as usize;
        let stall_substeps = ((cfg.stall_time / dt).ceil() as usize).max(1);
        let v_max = WHEEL_RADIUS * cfg.max_wheel_speed;
        let w_max = 2.0 * WHEEL_RADIUS * cfg.max_wheel_speed / WHEEL_BASE;
        let (tol, turn_threshold) = (cfg.position_tolerance, cfg.turn_threshold_deg.to_radians());
        let (kw, kv) = (cfg.heading_gain, cfg.speed_gain);
        let mut stalled = 0usize;
        let mut last = self.pose();
        self.nav.drive(max_substeps, |p: Pose, k, in_contact| {
            if k > 0 {
                // Stall detection: blocked by a wall, neither moving nor turning.
                let moved = (p.x - last.x).hypot(p.y - last.y) + (p.theta - last.theta).abs() * 0.2;
                stalled = if in_contact && moved < 1e-3 {
                    stalled + 1
                } else {
                    0
                };
                if stalled >= stall_substeps {
                    return None;
                }
            }
            last = p;
            let (ex, ey) = (target[0] - p.x, target[1] - p.y);
            let dist = ex.hypot(ey);
            if dist < tol {
                return None;
            }
            let err = wrap_angle(ey.atan2(ex) - p.theta);
            // Aim to cancel the heading error within one sub-step at most.
            let omega = (kw * err)
                .clamp(-w_max, w_max)
                .clamp(-err.abs() / dt, err.abs() / dt);
            let v = if err.abs() > turn_threshold {
                0.0
            } else {
                (kv * dist).min(v_max).min(dist / dt) * err.cos()
            };
            let mut w = WheelSpeeds::from_body_velocity(v, omega);
            // Keep both wheels within the controller's limit, preserving the turn rate.
            let excess = w.left.abs().max(w.right.abs()) / cfg.max_wheel_speed;
            if excess > 1.0 {
                w = WheelSpeeds::new(w.left / excess, w.right / excess);
            }
            Some(w)
        })
    }
}

impl Env for GridTask {
    fn state_space(&self) -> &StateSpace {
        &self.space
    }

    fn n_actions(&self) -> usize {
        MOVES.len()
    }

    fn reset(&mut self, seed: u64) -> ibsr_core::Result<usize> {
        self.nav.reset(seed)?;
        Ok(self.state())
    }

    fn step(&mut self, action: usize) -> ibsr_core::Result<Transition> {
        if action >= MOVES.len() {
            return Err(ibsr_core::Error::ActionOutOfRange {
                action,
                n_actions: MOVES.len(),
            });
        }
        let before = self.nav.estimated_goal_distance();
        let collision = self.run_move(action);
        // The radius test stays inside `finish_step` (distance computed once, as before).
        let in_goal_cell = (self.config.goal_region == GoalRegion::Cell)
            .then(|| self.is_goal_position(self.pose().position()));
        let out = self.nav.finish_step(before, collision, in_goal_cell);
        Ok(out.transition(self.state()))
    }

    fn heuristic(&self, out: &mut [f64]) {
        for (a, h) in out.iter_mut().enumerate().take(MOVES.len()) {
            let t = if MOVES[a] == (0, 0) {
                let (i, j) = self.estimated_cell();
                self.cells.centre(i, j)
            } else {
                self.target(a)
            };
            *h = self.nav.distance_to_goal(t);
        }
    }

    fn position(&self) -> [f64; 2] {
        self.pose().position()
    }

    fn localisation_error(&self) -> Option<f64> {
        self.nav.localisation_error()
    }
}
