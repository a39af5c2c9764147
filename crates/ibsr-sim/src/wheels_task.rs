//! The `wheels` task: the reference framework's navigation task (docs/design.md §6).

use ibsr_core::{Discretiser, Env, StateSpace, Transition};
use serde::{Deserialize, Serialize};

use crate::config::TaskConfig;
use crate::error::{Result, SimError, check_positive, check_substeps};
use crate::localisation::MclConfig;
use crate::nav::{Navigation, front_groups, heading_sector};
use crate::odometry::OdometryNoise;
use crate::pose_source::{LocalisationConfig, PoseSource};
use crate::reward::RewardConfig;
use crate::robot::{WheelSpeeds, integrate};
use crate::scene::Scene;
use crate::sonar::SonarNoise;
use crate::statics::SceneStatics;
use crate::world::PhysicsConfig;

/// The 9 actions' wheel speeds `(left, right)` in rad/s, index `3·i + j` for left speed
/// `{−1, 0, +1}[i]` and right speed `{−1, 0, +1}[j]`, with the reference framework's remaps:
/// both backward → both forward at 2 rad/s; one stopped and one backward → stop.
pub const WHEELS_ACTIONS: [(f64, f64); 9] = [
    (2.0, 2.0), // (−1, −1) remapped: both forward, faster
    (0.0, 0.0), // (−1, 0) remapped: stop
    (-1.0, 1.0),
    (0.0, 0.0), // (0, −1) remapped: stop
    (0.0, 0.0),
    (0.0, 1.0),
    (1.0, -1.0),
    (1.0, 0.0),
    (1.0, 1.0),
];

/// Configuration of the [`WheelsTask`]. `Default` = the reference framework's values.
/// Deserialises from JSON or TOML with unknown keys rejected and missing keys defaulted.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct WheelsTaskConfig {
    /// Physics sub-step and solver.
    pub physics: PhysicsConfig,
    /// The reward scheme.
    pub reward: RewardConfig,
    /// Goal radius (m); `None` = the scene's.
    pub goal_radius: Option<f64>,
    /// Simulated time of one step (s): a whole number of physics sub-steps.
    pub step_duration: f64,
    /// Levels of x (equal slices of the area's width).
    pub x_levels: usize,
    /// Levels of y (equal slices of the area's height).
    pub y_levels: usize,
    /// Heading sectors (sector 0 centred on east).
    pub heading_sectors: usize,
    /// Interval values of the three front sonar groups (default one split at 0.2 m: 2 levels).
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

impl Default for WheelsTaskConfig {
    fn default() -> Self {
        WheelsTaskConfig {
            physics: PhysicsConfig::default(),
            reward: RewardConfig::default(),
            goal_radius: None,
            step_duration: 1.0,
            x_levels: 4,
            y_levels: 4,
            heading_sectors: 8,
            sonar_bounds: vec![0.2],
            noise: SonarNoise::default(),
            pose_source: PoseSource::default(),
            odometry: OdometryNoise::default(),
            mcl: MclConfig::default(),
        }
    }
}

impl TaskConfig for WheelsTaskConfig {
    const WHAT: &'static str = "wheels task";
}

impl WheelsTaskConfig {
    /// Checks every parameter.
    pub fn validate(&self) -> Result<()> {
        check_positive("step_duration", self.step_duration)?;
        self.physics.validate()?;
        check_substeps("step_duration", self.step_duration, self.physics.dt)?;
        // A step runs whole sub-steps and the heuristic integrates `step_duration`: the two
        // agree only if the duration is a whole number of sub-steps.
        let n = (self.step_duration / self.physics.dt).round();
        if n < 1.0 || (n * self.physics.dt - self.step_duration).abs() > 1e-9 * self.step_duration {
            return Err(SimError::invalid(
                "step_duration",
                self.step_duration,
                format!(
                    "must be a whole number (at least 1) of physics sub-steps of {} s",
                    self.physics.dt
                ),
            ));
        }
        for (name, v) in [
            ("x_levels", self.x_levels),
            ("y_levels", self.y_levels),
            ("heading_sectors", self.heading_sectors),
        ] {
            if v == 0 || v > 1000 {
                return Err(SimError::invalid(name, v, "must lie in 1..=1000"));
            }
        }
        Discretiser::new(self.sonar_bounds.clone()).map_err(SimError::from)?;
        self.localisation().validate()
    }

    /// The pose source with its odometry and filter parameters.
    pub(crate) fn localisation(&self) -> LocalisationConfig {
        LocalisationConfig::of(self.pose_source, self.odometry, self.mcl)
    }
}

/// The `wheels` task: each step holds one of 9 wheel-speed pairs ([`WHEELS_ACTIONS`]) for
/// `step_duration` (1 s); the state is x (4 levels), y (4), heading (8) and the three front
/// sonar groups (sonars 1–2, 3–4, 5–6, minimum of each, 2 levels split at 0.2 m): 1024
/// states, mixed-radix in that order (x fastest). `I(s'_a)` is the distance to the goal of
/// the pose reached by integrating the kinematics of action `a` over one step in free space.
///
/// ```
/// use ibsr_core::Env;
/// use ibsr_sim::{Scene, WheelsTask, WheelsTaskConfig};
/// let mut task = WheelsTask::new(Scene::builtin("maze4x4")?, WheelsTaskConfig::default())?;
/// task.reset(0)?;
/// assert_eq!(task.state_space().n_states(), 1024);
/// let x0 = task.pose().x;
/// task.step(8)?; // both wheels forward at 1 rad/s for 1 s: 0.0975 m east
/// assert!((task.pose().x - x0 - 0.0975).abs() < 1e-3);
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
#[derive(Debug)]
pub struct WheelsTask {
    nav: Navigation,
    config: WheelsTaskConfig,
    space: StateSpace,
    sonar_levels: Discretiser,
}

impl WheelsTask {
    /// A wheels task in `scene`.
    pub fn new(scene: Scene, config: WheelsTaskConfig) -> Result<Self> {
        Self::with_statics(scene, config, &SceneStatics::default())
    }

    /// A wheels task in `scene` whose walls and MCL map come from `statics` (the scene's,
    /// shared with other tasks in it).
    pub(crate) fn with_statics(
        scene: Scene,
        config: WheelsTaskConfig,
        statics: &SceneStatics,
    ) -> Result<Self> {
        config.validate()?;
        let sonar_levels = Discretiser::new(config.sonar_bounds.clone())?;
        let k = sonar_levels.n_levels();
        let space = StateSpace::new(vec![
            config.x_levels,
            config.y_levels,
            config.heading_sectors,
            k,
            k,
            k,
        ])?;
        let nav = Navigation::new(
            scene,
            statics,
            config.physics,
            config.reward,
            config.noise,
            config.goal_radius,
            &config.localisation(),
        )?;
        Ok(WheelsTask {
            nav,
            config,
            space,
            sonar_levels,
        })
    }

    /// The wheel speeds of action `a`.
    pub fn action_wheels(a: usize) -> Option<WheelSpeeds> {
        WHEELS_ACTIONS.get(a).map(|&(l, r)| WheelSpeeds::new(l, r))
    }

    crate::nav::robot_accessors!();

    /// The configuration.
    pub fn config(&self) -> &WheelsTaskConfig {
        &self.config
    }

    /// The discretised inputs `(x, y, heading, left, front, right)` of the current state
    /// (the pose ones from the estimated pose).
    pub fn features(&self) -> [usize; 6] {
        let p = self.estimated_pose();
        let scene = self.nav.scene();
        let slice = |v: f64, extent: f64, n: usize| {
            let k = (v / extent * n as f64).floor();
            if k.is_nan() || k < 0.0 {
                0
            } else {
                (k as usize).min(n - 1)
            }
        };
        let g = front_groups(self.nav.sonar());
        [
            slice(p.x, scene.width(), self.config.x_levels),
            slice(p.y, scene.height(), self.config.y_levels),
            heading_sector(p.theta, self.config.heading_sectors),
            self.sonar_levels.level(g[0]),
            self.sonar_levels.level(g[1]),
            self.sonar_levels.level(g[2]),
        ]
    }

    /// The current state index.
    pub fn state(&self) -> usize {
        let f = self.features();
        f.iter().zip(self.space.strides()).map(|(x, s)| x * s).sum()
    }
}

impl Env for WheelsTask {
    fn state_space(&self) -> &StateSpace {
        &self.space
    }

    fn n_actions(&self) -> usize {
        WHEELS_ACTIONS.len()
    }

    fn reset(&mut self, seed: u64) -> ibsr_core::Result<usize> {
        self.nav.reset(seed)?;
        Ok(self.state())
    }

    fn step(&mut self, action: usize) -> ibsr_core::Result<Transition> {
        let wheels = Self::action_wheels(action).ok_or(ibsr_core::Error::ActionOutOfRange {
            action,
            n_actions: WHEELS_ACTIONS.len(),
        })?;
        let before = self.nav.estimated_goal_distance();
        let n = (self.config.step_duration / self.nav.physics().dt)
            .round()
            .max(1.0) as usize;
        let collision = self.nav.drive(n, |_, _, _| Some(wheels));
        let out = self.nav.finish_step(before, collision, None);
        Ok(out.transition(self.state()))
    }

    fn heuristic(&self, out: &mut [f64]) {
        let p = self.estimated_pose();
        for (h, a) in out.iter_mut().zip(0..WHEELS_ACTIONS.len()) {
            let wheels = Self::action_wheels(a).unwrap_or_default();
            let next = integrate(p, wheels, self.config.step_duration);
            *h = self.nav.distance_to_goal(next.position());
        }
    }

    fn position(&self) -> [f64; 2] {
        self.pose().position()
    }

    fn localisation_error(&self) -> Option<f64> {
        self.nav.localisation_error()
    }
}
