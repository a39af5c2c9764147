//! The simulation state both navigation tasks share: world, sonar, goal, reward, trajectory.

use ibsr_core::{Rng, Transition};

use crate::error::Result;
use crate::pose::Pose;
use crate::reward::RewardConfig;
use crate::robot::{N_SONARS, SONAR_RANGE, WheelSpeeds};
use crate::scene::Scene;
use crate::sonar::SonarNoise;
use crate::world::{PhysicsConfig, World};

/// The accessors every task driving the robot has (`scene`, `pose`, `sonar`, `trajectory`,
/// `goal_radius`, `time`, `render`, `world`), written once for the tasks' `impl` blocks; the
/// task keeps its [`Navigation`] in a field `nav`.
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

        /// The goal radius in use (m).
        pub fn goal_radius(&self) -> f64 {
            self.nav.goal_radius()
        }

        /// Simulated time since the last reset (s).
        pub fn time(&self) -> f64 {
            self.nav.world.time()
        }

        /// Draws the scene with the robot, its current sonar cones and the trajectory since
        /// the last reset (for Gymnasium's `rgb_array` rendering).
        pub fn render(&self, options: &crate::render::RenderOptions) -> crate::render::Image {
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
    physics: PhysicsConfig,
    pub world: World,
    reward: RewardConfig,
    noise: SonarNoise,
    goal_radius: f64,
    /// Steps with a contact since the last reset (`n_c` of the collision-count reward).
    contacts: usize,
    rng: Rng,
    sonar: [f64; N_SONARS],
    trajectory: Vec<[f64; 2]>,
}

impl Navigation {
    pub fn new(
        scene: Scene,
        physics: PhysicsConfig,
        reward: RewardConfig,
        noise: SonarNoise,
        goal_radius: Option<f64>,
    ) -> Result<Self> {
        physics.validate()?;
        reward.validate()?;
        noise.validate()?;
        let goal_radius = match goal_radius {
            Some(r) => crate::error::check_positive("goal_radius", r)?,
            None => scene.goal().radius,
        };
        let world = World::new(&scene, &physics)?;
        let mut nav = Navigation {
            scene,
            physics,
            world,
            reward,
            noise,
            goal_radius,
            contacts: 0,
            rng: Rng::new(0),
            sonar: [SONAR_RANGE; N_SONARS],
            trajectory: Vec::new(),
        };
        nav.reset(0)?;
        Ok(nav)
    }

    /// Rebuilds the world from the scene (so that a reused task replays bit-identically) and
    /// reseeds the noise.
    pub fn reset(&mut self, seed: u64) -> Result<()> {
        self.world = World::new(&self.scene, &self.physics)?;
        self.rng = Rng::new(seed);
        self.contacts = 0;
        self.trajectory.clear();
        self.trajectory.push(self.world.pose().position());
        self.sense();
        Ok(())
    }

    /// Refreshes the sonar readings (noise applied).
    fn sense(&mut self) {
        self.world.sonar(&mut self.sonar);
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

    /// Ends a step: senses, pays the reward, records the position. The step is at the goal
    /// when `in_goal_region` says so, or (`None`) when the robot is within the goal radius.
    pub fn finish_step(
        &mut self,
        previous_distance: f64,
        collision: bool,
        in_goal_region: Option<bool>,
    ) -> StepOutcome {
        self.sense();
        let distance = self.goal_distance();
        let at_goal = in_goal_region.unwrap_or(distance <= self.goal_radius);
        self.contacts += usize::from(collision);
        let contacts = if collision { self.contacts } else { 0 };
        let reward =
            self.reward
                .reward(at_goal, &self.sonar, contacts, previous_distance, distance);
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

    pub fn distance_to_goal(&self, p: [f64; 2]) -> f64 {
        (p[0] - self.scene.goal().x).hypot(p[1] - self.scene.goal().y)
    }

    pub fn scene(&self) -> &Scene {
        &self.scene
    }

    /// The scene with the robot, its current sonar cones and the trajectory since the last
    /// reset: what both tasks draw for Gymnasium's `rgb_array` rendering.
    pub fn render(&self, options: &crate::render::RenderOptions) -> crate::render::Image {
        crate::render::render_rgb(
            &self.scene,
            options,
            &crate::render::Overlay {
                robot: Some(self.world.pose()),
                sonar: Some(self.sonar()),
                trajectory: self.trajectory(),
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
