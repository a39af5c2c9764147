//! The simulation state both navigation tasks share: world, sonar, goal, reward, trajectory.

use ibsr_core::{Rng, Transition};

use crate::error::Result;
use crate::pose::Pose;
use crate::pose_source::{LocalisationConfig, Localiser};
use crate::reward::RewardConfig;
use crate::robot::{N_SONARS, SONAR_RANGE, WheelSpeeds};
use crate::scene::Scene;
use crate::sonar::SonarNoise;
use crate::statics::SceneStatics;
use std::sync::Arc;

use crate::world::{PhysicsConfig, Walls, World};

/// The accessors every task driving the robot has (`scene`, `pose`, `sonar`, `trajectory`,
/// `estimated_pose`, `localisation_errors`, `goal_radius`, `time`, `render`, `world`), written
/// once for the tasks' `impl` blocks; the task keeps its [`Navigation`] in a field `nav`.
macro_rules! robot_accessors {
    () => {
        /// The scene.
        pub fn scene(&self) -> &crate::scene::Scene {
            self.nav.scene()
        }

        /// The robot's pose.
        pub fn pose(&self) -> crate::pose::Pose {
            self.nav.world.pose()
        }

        /// The sonar readings at the end of the last step (noise applied), metres.
        pub fn sonar(&self) -> [f64; crate::robot::N_SONARS] {
            *self.nav.sonar()
        }

        /// The positions at the start and at the end of every step since the last reset.
        pub fn trajectory(&self) -> &[[f64; 2]] {
            self.nav.trajectory()
        }

        /// The pose the learner sees: the configured `pose_source`'s estimate (the true pose
        /// for `truth`).
        pub fn estimated_pose(&self) -> crate::pose::Pose {
            self.nav.estimate()
        }

        /// The localisation error (m, estimated to true position) of every step since the
        /// last reset; empty for the `truth` pose source.
        pub fn localisation_errors(&self) -> &[f64] {
            self.nav.localisation_errors()
        }

        /// The Monte Carlo localisation filter, for the `mcl` pose source (`None` for the
        /// others): its particles, and its map, which the tasks built from one
        /// [`TaskSpec`](crate::TaskSpec) share.
        pub fn mcl(&self) -> Option<&crate::localisation::Mcl> {
            self.nav.mcl()
        }

        /// The goal radius in use (m).
        pub fn goal_radius(&self) -> f64 {
            self.nav.goal_radius()
        }

        /// Simulated time since the last reset (s).
        pub fn time(&self) -> f64 {
            self.nav.world.time()
        }

        /// Draws the scene with the robot, its current sonar cones and the trajectory since
        /// the last reset (for Gymnasium's `rgb_array` rendering); options outside their
        /// limits are an error, as for [`crate::render::render_rgb`].
        pub fn render(
            &self,
            options: &crate::render::RenderOptions,
        ) -> crate::error::Result<crate::render::Image> {
            self.nav.render(options)
        }

        /// The underlying world (read-only).
        pub fn world(&self) -> &crate::world::World {
            &self.nav.world
        }
    };
}
pub(crate) use robot_accessors;

/// What one task step observed at its end.
#[derive(Debug, Clone, Copy)]
pub(crate) struct StepOutcome {
    pub reward: f64,
    pub at_goal: bool,
    pub collision: bool,
}

impl StepOutcome {
    /// The step's transition into `next_state` (a navigation task never truncates).
    pub fn transition(self, next_state: usize) -> Transition {
        Transition {
            next_state,
            reward: self.reward,
            terminated: self.at_goal,
            truncated: false,
            collision: self.collision,
        }
    }
}

/// A scene's world with the robot, its (noisy) sonar readings, and the bookkeeping of an
/// episode.
#[derive(Debug)]
pub(crate) struct Navigation {
    scene: Scene,
    walls: Arc<Walls>,
    physics: PhysicsConfig,
    pub world: World,
    reward: RewardConfig,
    noise: SonarNoise,
    goal_radius: f64,
    localiser: Option<Localiser>,
    /// Steps with a contact since the last reset (`n_c` of the collision-count reward).
    contacts: usize,
    rng: Rng,
    sonar: [f64; N_SONARS],
    trajectory: Vec<[f64; 2]>,
}

impl Navigation {
    /// The navigation state in `scene`, whose static colliders and MCL map come from
    /// `statics` (the scene's, possibly shared with other tasks).
    pub fn new(
        scene: Scene,
        statics: &SceneStatics,
        physics: PhysicsConfig,
        reward: RewardConfig,
        noise: SonarNoise,
        goal_radius: Option<f64>,
        localisation: &LocalisationConfig,
    ) -> Result<Self> {
        physics.validate()?;
        reward.validate()?;
        noise.validate()?;
        let localiser = Localiser::new(&scene, localisation, statics)?;
        let walls = statics.walls(&scene);
        let goal_radius = match goal_radius {
            Some(r) => crate::error::check_positive("goal_radius", r)?,
            None => scene.goal().radius,
        };
        let world = World::in_walls(&walls, &physics, scene.start_pose())?;
        let mut nav = Navigation {
            scene,
            walls,
            physics,
            world,
            reward,
            noise,
            goal_radius,
            localiser,
            contacts: 0,
            rng: Rng::new(0),
            sonar: [SONAR_RANGE; N_SONARS],
            trajectory: Vec::new(),
        };
        // The world is fresh: start the episode in it rather than build another.
        nav.start_episode(0);
        Ok(nav)
    }

    /// Rebuilds the world from the scene's walls (so that a reused task replays
    /// bit-identically) and reseeds the noise and the localiser.
    pub fn reset(&mut self, seed: u64) -> Result<()> {
        self.world = World::in_walls(&self.walls, &self.physics, self.scene.start_pose())?;
        self.start_episode(seed);
        Ok(())
    }

    /// Starts an episode in a freshly built world: reseeds the noise, clears the
    /// trajectory, senses.
    fn start_episode(&mut self, seed: u64) {
        self.rng = Rng::new(seed);
        self.contacts = 0;
        self.trajectory.clear();
        self.trajectory.push(self.world.pose().position());
        self.sense();
        let start = self.world.pose();
        if let Some(localiser) = &mut self.localiser {
            localiser.reset(seed, start);
        }
    }

    /// Refreshes the sonar readings (noise applied: specular misses first, then dropouts and
    /// range noise).
    fn sense(&mut self) {
        if self.noise.specular > 0.0 {
            let mut incidences = [0.0; N_SONARS];
            self.world
                .sonar_with_incidence(&mut self.sonar, &mut incidences);
            self.noise
                .apply_specular(&mut self.sonar, &incidences, SONAR_RANGE, &mut self.rng);
        } else {
            self.world.sonar(&mut self.sonar);
        }
        self.noise
            .apply(&mut self.sonar, SONAR_RANGE, &mut self.rng);
    }

    /// Runs `substeps` physics sub-steps with wheel speeds chosen by `control` from the pose
    /// before each sub-step (returning `None` ends the move early). Returns whether the body
    /// touched a wall.
    pub fn drive(
        &mut self,
        max_substeps: usize,
        mut control: impl FnMut(Pose, usize, bool) -> Option<WheelSpeeds>,
    ) -> bool {
        let mut touched = false;
        let mut in_contact = false;
        for k in 0..max_substeps {
            let Some(wheels) = control(self.world.pose(), k, in_contact) else {
                break;
            };
            in_contact = self.world.step(wheels);
            touched |= in_contact;
        }
        touched
    }

    /// Ends a step: senses, updates the pose estimate, pays the reward (the goal test on the
    /// true pose: at the goal when `in_goal_region` says so, or (`None`) when the robot is
    /// within the goal radius; the shaped reward's progress from
    /// `previous_estimated_distance`, the estimated distance to the goal before the step, to
    /// the estimated distance after it), records the position.
    pub fn finish_step(
        &mut self,
        previous_estimated_distance: f64,
        collision: bool,
        in_goal_region: Option<bool>,
    ) -> StepOutcome {
        self.sense();
        let truth = self.world.pose();
        if let Some(localiser) = &mut self.localiser {
            localiser.advance(truth, &self.sonar);
        }
        let at_goal = in_goal_region.unwrap_or(self.goal_distance() <= self.goal_radius);
        self.contacts += usize::from(collision);
        let contacts = if collision { self.contacts } else { 0 };
        let reward = self.reward.reward(
            at_goal,
            &self.sonar,
            contacts,
            previous_estimated_distance,
            self.estimated_goal_distance(),
        );
        self.trajectory.push(self.world.pose().position());
        StepOutcome {
            reward,
            at_goal,
            collision,
        }
    }

    pub fn goal_distance(&self) -> f64 {
        let p = self.world.pose();
        (p.x - self.scene.goal().x).hypot(p.y - self.scene.goal().y)
    }

    /// The distance from the estimated position to the goal (the true one for `truth`).
    pub fn estimated_goal_distance(&self) -> f64 {
        self.distance_to_goal(self.estimate().position())
    }

    /// The pose the learner sees: the localiser's estimate, or the truth without one.
    pub fn estimate(&self) -> Pose {
        match &self.localiser {
            Some(l) => l.estimate(),
            None => self.world.pose(),
        }
    }

    /// The point of the world the robot means when it aims at `p` in its estimated frame:
    /// `p` moved by the rigid motion that takes the estimated pose onto the true one (the
    /// point itself for `truth`). A controller that drives to it drives where the robot
    /// believes `p` is.
    pub fn estimated_to_world(&self, p: [f64; 2]) -> [f64; 2] {
        let Some(localiser) = &self.localiser else {
            return p;
        };
        let (est, truth) = (localiser.estimate(), self.world.pose());
        let (s, c) = (truth.theta - est.theta).sin_cos();
        let (dx, dy) = (p[0] - est.x, p[1] - est.y);
        [truth.x + c * dx - s * dy, truth.y + s * dx + c * dy]
    }

    /// The localisation error of the last step (m), `None` for the `truth` pose source.
    pub fn localisation_error(&self) -> Option<f64> {
        let localiser = self.localiser.as_ref()?;
        Some(localiser.errors().last().copied().unwrap_or(0.0))
    }

    /// The localisation errors of the steps since the last reset (empty for `truth`).
    pub fn localisation_errors(&self) -> &[f64] {
        self.localiser.as_ref().map_or(&[], |l| l.errors())
    }

    pub fn mcl(&self) -> Option<&crate::localisation::Mcl> {
        self.localiser.as_ref().and_then(|l| l.mcl())
    }

    pub fn distance_to_goal(&self, p: [f64; 2]) -> f64 {
        (p[0] - self.scene.goal().x).hypot(p[1] - self.scene.goal().y)
    }

    pub fn scene(&self) -> &Scene {
        &self.scene
    }

    /// The scene with the robot, its current sonar cones and the trajectory since the last
    /// reset: what both tasks draw for Gymnasium's `rgb_array` rendering.
    pub fn render(
        &self,
        options: &crate::render::RenderOptions,
    ) -> crate::error::Result<crate::render::Image> {
        crate::render::render_rgb(
            &self.scene,
            options,
            &crate::render::Overlay {
                robot: Some(self.world.pose()),
                sonar: Some(self.sonar()),
                trajectory: self.trajectory(),
                time: self.world.time(),
            },
        )
    }

    pub fn sonar(&self) -> &[f64; N_SONARS] {
        &self.sonar
    }

    pub fn trajectory(&self) -> &[[f64; 2]] {
        &self.trajectory
    }

    pub fn goal_radius(&self) -> f64 {
        self.goal_radius
    }

    pub fn physics(&self) -> &PhysicsConfig {
        &self.physics
    }
}

/// The three front sonar groups' readings (min over each group), left to right:
/// sonars 1–2 (50°, 30°), 3–4 (±10°), 5–6 (−30°, −50°).
pub fn front_groups(readings: &[f64; N_SONARS]) -> [f64; 3] {
    [
        readings[1].min(readings[2]),
        readings[3].min(readings[4]),
        readings[5].min(readings[6]),
    ]
}

/// The heading sector of `theta` among `n` equal sectors, sector 0 centred on east, counted
/// counter-clockwise (`n` of 0 or 1: a single sector, 0; a NaN heading reads as sector 0).
pub fn heading_sector(theta: f64, n: usize) -> usize {
    if n <= 1 {
        return 0;
    }
    let width = std::f64::consts::TAU / n as f64;
    let k = ((theta + width / 2.0).rem_euclid(std::f64::consts::TAU) / width).floor() as usize;
    k.min(n - 1)
}
