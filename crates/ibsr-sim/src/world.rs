//! The rapier2d world: static walls and a dynamic Pioneer 3-DX driven by wheel speeds.
//!
//! # Why a dynamic body
//! The robot is a dynamic rigid body in a zero-gravity, top-down world. Every physics
//! sub-step sets its linear and angular velocity from the wheel speeds through the
//! differential-drive kinematics (integrated exactly over the sub-step); rapier's contact solver then removes any velocity that
//! would push the body into a wall (the robot slides along it or stops), and continuous
//! collision detection (CCD) prevents tunnelling through thin walls at full speed with
//! large sub-steps. A kinematic body would instead need a hand-written collision response
//! (translation by shape casts *and* a rotation check), duplicating what the solver does.
//! The mass properties are placed at the rotation centre (the wheel axle midpoint), so the
//! commanded velocity is exactly the velocity of the robot's reference point.
//!
//! Rapier allows contacts to overlap by at most its allowed linear error (about 1 mm with
//! the default parameters); the wall tests bound the penetration depth by 5 mm.
//!
//! # Movers
//! Each of the scene's movers ([`crate::movers`]) is a kinematic, position-based rapier body:
//! before every rapier step it is given, as its next position, where the clock puts it at the
//! end of that step ([`Mover::position_at`]), and rapier moves it there, pushing the robot
//! out of its way (a kinematic body has infinite mass; it passes through walls and other
//! movers, which are not dynamic). Touching a mover counts as a contact like touching a wall
//! ([`World::in_contact`]), and the sonar sees movers where they are ([`World::sonar`]).
//!
//! A mover's collider is enabled only while the mover is near the robot: within the robot's
//! and the mover's bounding disks plus 3.2 times the distance the two can close in one
//! sub-step, plus 5 cm (twice the closing distance, and the prediction distance, with room to
//! spare). A mover farther away cannot touch the robot before the next sub-step, and a
//! disabled collider costs rapier's broad phase nothing, whereas a moving enabled one is
//! re-inserted into its tree every few sub-steps (for 10 movers in a 400-stick scene, more
//! than the rest of a step). While its collider is disabled a mover's body waits where it
//! was (moving it would make rapier refit its whole tree every step); when the mover comes
//! near again its body is put where the clock has it and moves on. The sonar and the contact
//! test always see every mover at the clock's position.

use std::sync::{Arc, Mutex};

use rapier2d::math::Vector;
use rapier2d::prelude::{
    ColliderBuilder, ColliderHandle, ColliderSet, MassProperties, PhysicsWorld, RigidBodyBuilder,
    RigidBodyHandle,
};

use crate::movers::{Mover, Track};

use crate::error::{Result, SimError};
use crate::pose::Pose;
use crate::robot::{self, N_SONARS, WheelSpeeds};
use crate::scene::{Obstacle, Scene};
use crate::sonar::{self, SonarTarget};
use crate::target_grid::TargetGrid;

/// How close (m) the body must come to a wall to count as touching it.
pub const CONTACT_DISTANCE: f64 = 0.005;

/// The largest rotation (rad) one rapier step is asked for: rapier clamps the angular
/// velocity so that a step turns at most π/4 (≈ 0.785); this stays clear of it.
const MAX_ROTATION_PER_STEP: f64 = 0.75;

/// Physics parameters.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PhysicsConfig {
    /// Duration of one physics sub-step (s).
    pub dt: f64,
    /// Solver iterations per sub-step (rapier's default is 4).
    pub solver_iterations: usize,
}

impl Default for PhysicsConfig {
    fn default() -> Self {
        PhysicsConfig {
            dt: 0.05,
            solver_iterations: 4,
        }
    }
}

impl PhysicsConfig {
    /// Checks the parameters.
    pub fn validate(&self) -> Result<()> {
        crate::error::check_positive("physics.dt", self.dt)?;
        if self.dt > 1.0 {
            return Err(SimError::invalid(
                "physics.dt",
                self.dt,
                "must be at most 1 s",
            ));
        }
        if self.solver_iterations == 0 || self.solver_iterations > 64 {
            return Err(SimError::invalid(
                "physics.solver_iterations",
                self.solver_iterations,
                "must lie in 1..=64",
            ));
        }
        Ok(())
    }
}

/// A scene's static colliders, built once and shared by every world of the scene
/// (docs/design.md §8): the rapier collider set of the walls and obstacles, as inserted into
/// an empty world, and the same rectangles prepared as sonar targets. A world copies the
/// collider set (rapier's shapes are shared, not rebuilt) and shares the targets, so it is
/// the world [`World::with_robot_at`] builds from scratch, entry for entry.
pub struct Walls {
    colliders: ColliderSet,
    targets: Arc<[SonarTarget]>,
    /// The targets' grid, for scenes with many of them ([`TargetGrid::new`]).
    grid: Option<Arc<TargetGrid>>,
    /// The scene's movers: not static, each world builds their bodies ([`World::in_walls`]).
    movers: Arc<[Mover]>,
    /// Their paths, prepared once.
    tracks: Arc<[Track]>,
    /// The colliders as rectangles, for the crowding check.
    obstacles: Vec<Obstacle>,
    /// Names the scene in errors.
    origin: String,
    /// The contact margins (`f32` bits) at which the crowding check has passed: a world
    /// built at a margin already checked (every reset of a task) skips it.
    uncrowded_at: Mutex<Vec<u32>>,
}

impl Walls {
    /// The colliders of `scene` ([`Scene::colliders`]: obstacles, then boundary walls).
    pub fn new(scene: &Scene) -> Walls {
        let obstacles = scene.colliders();
        let mut colliders = ColliderSet::new();
        for o in &obstacles {
            let (opose, shape) = crate::shapes::obstacle_shape(o);
            colliders.insert(
                ColliderBuilder::cuboid(shape.half_extents.x, shape.half_extents.y)
                    .position(opose)
                    .friction(0.0),
            );
        }
        let targets: Arc<[SonarTarget]> = obstacles.iter().map(SonarTarget::new).collect();
        Walls {
            colliders,
            grid: TargetGrid::new(&targets).map(Arc::new),
            targets,
            movers: scene.movers().into(),
            tracks: scene.movers().iter().map(Track::new).collect(),
            obstacles,
            origin: format!("scene `{}`", scene.name()),
            uncrowded_at: Mutex::new(Vec::new()),
        }
    }

    /// Checks that at most [`crate::scene::MAX_CROWDED_PAIRS`] pairs of the colliders have
    /// bounding boxes within `margin` (m) of each other (rapier's broad phase keeps a pair for
    /// each), once per margin.
    fn check_crowding(&self, margin: f32) -> Result<()> {
        // A poisoned lock only means another thread panicked while holding it; the list it
        // guards is still a list of margins that passed.
        let mut passed = self
            .uncrowded_at
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner);
        if passed.contains(&margin.to_bits()) {
            return Ok(());
        }
        crate::crowding::check_crowding(&self.obstacles, margin).map_err(|message| {
            SimError::InvalidField {
                origin: self.origin.clone(),
                field: "obstacles".into(),
                message,
            }
        })?;
        passed.push(margin.to_bits());
        Ok(())
    }
}

impl std::fmt::Debug for Walls {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Walls")
            .field("n_colliders", &self.targets.len())
            .field("n_movers", &self.movers.len())
            .finish()
    }
}

/// A scene's rapier world with the robot in it.
pub struct World {
    physics: PhysicsWorld,
    robot: RigidBodyHandle,
    targets: Arc<[SonarTarget]>,
    grid: Option<Arc<TargetGrid>>,
    movers: Arc<[Mover]>,
    tracks: Arc<[Track]>,
    /// The movers' kinematic bodies and their colliders, in the order of `movers`.
    mover_bodies: Vec<(RigidBodyHandle, ColliderHandle)>,
    /// How far (m) beyond the robot's and a mover's bounding disks the mover's collider is
    /// enabled.
    mover_margin: f64,
    /// The movers where they are now (at `time`), as sonar and contact targets.
    mover_targets: Vec<SonarTarget>,
    wheels: WheelSpeeds,
    time: f64,
    dt: f64,
    solver_iterations: usize,
}

impl std::fmt::Debug for World {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("World")
            .field("pose", &self.pose())
            .field("time", &self.time)
            .field("n_colliders", &self.targets.len())
            .finish()
    }
}

impl World {
    /// Builds the world of `scene` with the robot at the scene's start pose.
    ///
    /// Fails with [`SimError::InvalidField`] (`obstacles`) if more than
    /// [`crate::scene::MAX_CROWDED_PAIRS`] pairs of the scene's colliders lie within
    /// rapier's contact margins of each other (which grow with `config.dt`), before anything
    /// is allocated for them.
    pub fn new(scene: &Scene, config: &PhysicsConfig) -> Result<World> {
        Self::with_robot_at(scene, config, scene.start_pose())
    }

    /// Builds the world of `scene` with the robot at `pose` (not checked for overlaps with
    /// obstacles, unlike a scene's start pose: a robot placed inside a wall is in contact
    /// from the first step).
    pub fn with_robot_at(scene: &Scene, config: &PhysicsConfig, pose: Pose) -> Result<World> {
        Self::in_walls(&Walls::new(scene), config, pose)
    }

    /// The world of the scene whose static colliders are `walls` ([`Walls::new`]), with the
    /// robot at `pose`: the same world as [`World::with_robot_at`] on that scene, without
    /// rebuilding the colliders.
    pub fn in_walls(walls: &Walls, config: &PhysicsConfig, pose: Pose) -> Result<World> {
        config.validate()?;
        if !(pose.x.is_finite() && pose.y.is_finite() && pose.theta.is_finite()) {
            return Err(SimError::invalid(
                "pose",
                format!("{pose:?}"),
                "must be finite",
            ));
        }
        let mut physics = PhysicsWorld::new();
        physics.gravity = Vector::ZERO;
        physics.integration_parameters.dt = config.dt as f32;
        physics.integration_parameters.num_solver_iterations = config.solver_iterations;
        // The robot is pushed into walls by a velocity it re-asserts every sub-step: tighten
        // the tolerated overlap (5 mm by default) so that the body stays out of the walls.
        physics
            .integration_parameters
            .normalized_allowed_linear_error = 0.001;
        // Speculative contacts: predict contacts as far as any point of the body can travel
        // in one sub-step (the fastest point is a corner of a robot spinning on the spot at
        // full wheel speed), so that the solver sees every wall before reaching it.
        let mut fastest = robot::WHEEL_RADIUS
            * robot::MAX_WHEEL_SPEED
            * (1.0 + 2.0 * robot::turning_radius() / robot::WHEEL_BASE);
        // A mover and the robot close in at up to the sum of their speeds (the fastest
        // mover's is 0 without movers: those scenes keep the contacts they always had).
        fastest += Track::fastest(&walls.tracks);
        // Twice what the robot and a mover can close in on each other in a sub-step, plus
        // the prediction distance: a collider enabled at this distance is in rapier's broad
        // phase well before the bodies can touch.
        let mover_margin = 2.0 * fastest * config.dt + 1.2 * fastest * config.dt + 0.05;
        physics
            .integration_parameters
            .normalized_prediction_distance = (1.2 * fastest * config.dt).max(0.02) as f32;
        // rapier loosens each collider's box by half the prediction distance and by its
        // change-detection skin (4 cm) before pairing them: count the pairs it will keep.
        walls.check_crowding(physics.integration_parameters.prediction_distance() / 2.0 + 0.04)?;
        // The static colliders, as `Walls::new` inserted them into an empty set: the same
        // handles and pending changes as inserting them here one by one.
        physics.colliders = walls.colliders.clone();
        let half = crate::shapes::body_cuboid().half_extents;
        let inertia = robot::MASS
            * ((robot::BODY_LENGTH.powi(2) + robot::BODY_WIDTH.powi(2)) / 12.0
                + robot::BODY_OFFSET.powi(2));
        let body = RigidBodyBuilder::dynamic()
            .pose(pose.to_rapier())
            .ccd_enabled(true)
            .can_sleep(false)
            .additional_mass_properties(MassProperties::new(
                Vector::ZERO,
                robot::MASS as f32,
                inertia as f32,
            ));
        let collider = ColliderBuilder::cuboid(half.x, half.y)
            .translation(crate::shapes::body_offset())
            .density(0.0)
            .friction(0.0);
        let (robot, _) = physics.insert(body, collider);
        let mut mover_bodies = Vec::with_capacity(walls.movers.len());
        let mut mover_targets = Vec::with_capacity(walls.movers.len());
        for (m, track) in walls.movers.iter().zip(walls.tracks.iter()) {
            let (mpose, target) = track.placed_at(0.0);
            let near =
                Self::mover_is_near(pose.position(), m, track.position_at(0.0), mover_margin);
            let body = RigidBodyBuilder::kinematic_position_based().pose(mpose);
            let collider = ColliderBuilder::new(m.parry_shape())
                .friction(0.0)
                .enabled(near);
            mover_bodies.push(physics.insert(body, collider));
            mover_targets.push(target);
        }
        Ok(World {
            physics,
            robot,
            targets: Arc::clone(&walls.targets),
            grid: walls.grid.clone(),
            mover_targets,
            movers: Arc::clone(&walls.movers),
            tracks: Arc::clone(&walls.tracks),
            mover_bodies,
            mover_margin,
            wheels: WheelSpeeds::default(),
            time: 0.0,
            dt: config.dt,
            solver_iterations: config.solver_iterations,
        })
    }

    /// The sub-step duration (s).
    pub fn dt(&self) -> f64 {
        self.dt
    }

    /// Simulated time since the world was built (s).
    pub fn time(&self) -> f64 {
        self.time
    }

    /// The robot's pose (reference point = rotation centre).
    pub fn pose(&self) -> Pose {
        let body = &self.physics.bodies[self.robot];
        let p = body.position();
        Pose::new(
            f64::from(p.translation.x),
            f64::from(p.translation.y),
            f64::from(p.rotation.angle()),
        )
    }

    /// The wheel speeds of the last sub-step (after clipping).
    pub fn wheels(&self) -> WheelSpeeds {
        self.wheels
    }

    /// Advances one sub-step with the wheels turning at `wheels` (clipped to the Pioneer's
    /// limit). Returns whether the body touches a wall after the step.
    ///
    /// Rapier caps a body's rotation at π/4 per physics step. When the commanded turn over
    /// `dt` would exceed that (fast spins with long sub-steps), the sub-step is run as several
    /// equal rapier steps, so the robot still follows the differential-drive arc; at the
    /// default sub-steps a single rapier step is always enough.
    pub fn step(&mut self, wheels: WheelSpeeds) -> bool {
        let wheels = wheels.clamped();
        self.wheels = wheels;
        let (v, omega) = wheels.body_velocity();
        let n = self.solver_iterations as f64;
        // The rotation one rapier step of length h asks for is n·tan(|ω|h/n) (see
        // `rapier_step`); keep it below MAX_ROTATION_PER_STEP.
        let max_turn = n * (MAX_ROTATION_PER_STEP / n).atan();
        let parts = ((omega.abs() * self.dt / max_turn).ceil() as usize).max(1);
        let mut touched = false;
        let end = self.time + self.dt;
        if parts == 1 {
            self.rapier_step(v, omega, self.dt, [self.time, end]);
        } else {
            let h = self.dt / parts as f64;
            self.physics.integration_parameters.dt = h as f32;
            let time = self.time;
            let at = |k: usize| {
                if k < parts { time + k as f64 * h } else { end }
            };
            for k in 0..parts {
                let span = [at(k), at(k + 1)];
                self.rapier_step(v, omega, h, span);
                if k + 1 < parts {
                    touched |= self.in_contact();
                }
            }
            self.physics.integration_parameters.dt = self.dt as f32;
        }
        self.time = end;
        touched | self.in_contact()
    }

    /// One rapier step of length `h` (the integration parameters' `dt`) at body velocities
    /// `(v, ω)`, from simulated time `start` to `end` (s), where the movers are taken to.
    fn rapier_step(&mut self, v: f64, omega: f64, h: f64, [start, end]: [f64; 2]) {
        let robot_at = self.pose().position();
        for (((m, track), &(body, collider)), target) in self
            .movers
            .iter()
            .zip(self.tracks.iter())
            .zip(&self.mover_bodies)
            .zip(&mut self.mover_targets)
        {
            let (pose, placed) = track.placed_at(end);
            let near = Self::mover_is_near(robot_at, m, placed.centre(), self.mover_margin);
            *target = placed;
            let enabled = self.physics.colliders[collider].is_enabled();
            if !near {
                if enabled {
                    self.physics.colliders[collider].set_enabled(false);
                }
                // A body whose collider is disabled stays put: moving it would make rapier
                // refit its whole tree every step.
                continue;
            }
            let body = &mut self.physics.bodies[body];
            if !enabled {
                // Back near the robot: put the body where the clock has it now, then move it.
                body.set_position(track.placed_at(start).0, true);
                self.physics.colliders[collider].set_enabled(true);
            }
            body.set_next_kinematic_position(pose);
        }
        let body = &mut self.physics.bodies[self.robot];
        let theta = f64::from(body.rotation().angle());
        // Rapier moves the body along a straight chord per sub-step. Aim the chord at where
        // the exact unicycle solution ends after `h` (heading θ + ωh/2, length
        // v·h·sinc(ωh/2)), so that with constant wheel speeds every sub-step lands on the
        // analytic arc instead of spiralling outwards as explicit Euler would.
        let half_turn = omega * h / 2.0;
        let chord = if half_turn.abs() < 1e-9 {
            1.0
        } else {
            half_turn.sin() / half_turn
        };
        let (s, c) = (theta + half_turn).sin_cos();
        body.set_linvel(
            Vector::new((c * v * chord) as f32, (s * v * chord) as f32),
            true,
        );
        // Rapier's solver sub-steps (one per solver iteration) each turn the body by
        // atan(ω·h/n) (a linearised rotation, renormalised). Ask for tan(ω_true·h/n)·n/h
        // so that the heading advances by exactly ω_true·h.
        let n = self.solver_iterations as f64;
        let angvel = (omega * h / n).tan() * n / h;
        body.set_angvel(angvel as f32, true);
        self.physics.step();
    }

    /// Whether mover `m` centred on `at` lies within `margin` (m) of the robot's reach from
    /// `robot_at` (its rotation centre).
    fn mover_is_near(robot_at: [f64; 2], m: &Mover, at: [f64; 2], margin: f64) -> bool {
        let reach = robot::turning_radius() + m.bounding_radius() + margin;
        (at[0] - robot_at[0]).hypot(at[1] - robot_at[1]) <= reach
    }

    /// Whether the robot's body touches a wall or a mover (where it is now): lies within
    /// [`CONTACT_DISTANCE`] of it (or, within rapier's tolerance, overlaps it). Computed with
    /// parry distance queries, since the narrow phase also reports speculative contacts that
    /// are not touching yet.
    pub fn in_contact(&self) -> bool {
        let pose = self.pose();
        let body_pose = crate::shapes::body_pose(pose);
        let body = crate::shapes::body_cuboid();
        let reach = (crate::robot::turning_radius() + CONTACT_DISTANCE) as f32;
        let centre = body_pose.translation;
        let touches = |t: &SonarTarget| {
            sonar::aabb_distance(t.aabb(), centre) <= reach
                && rapier2d::parry::query::distance(&body_pose, &body, t.pose(), t.shape())
                    .map(|d| f64::from(d.distance) <= CONTACT_DISTANCE)
                    .unwrap_or(false)
        };
        let statics = match &self.grid {
            Some(grid) => grid.any_near(centre, reach, |k| touches(&self.targets[k])),
            None => self.targets.iter().any(touches),
        };
        statics || self.mover_targets.iter().any(touches)
    }

    /// All 16 sonar readings (m), noise-free, of the walls and of the movers where they are
    /// now.
    pub fn sonar(&self, out: &mut [f64; N_SONARS]) {
        sonar::ring_indexed(
            self.pose(),
            &self.targets,
            self.grid.as_deref(),
            &self.mover_targets,
            out,
            None,
        );
    }

    /// All 16 sonar readings (m), noise-free, and each echo's angle of incidence (rad; see
    /// [`sonar::cone_reading_with_incidence`]).
    pub fn sonar_with_incidence(
        &self,
        out: &mut [f64; N_SONARS],
        incidences: &mut [f64; N_SONARS],
    ) {
        sonar::ring_indexed(
            self.pose(),
            &self.targets,
            self.grid.as_deref(),
            &self.mover_targets,
            out,
            Some(incidences),
        );
    }

    /// The static colliders as sonar targets.
    pub fn targets(&self) -> &[SonarTarget] {
        &self.targets
    }

    /// The scene's movers.
    pub fn movers(&self) -> &[Mover] {
        &self.movers
    }

    /// The movers' centres now (at [`World::time`]), in the order of [`World::movers`], as
    /// the sonar and the contact test see them: the clock's positions
    /// ([`Mover::position_at`]) in single precision. (Their rapier bodies are there too while
    /// near the robot; farther away a body waits where it was, see the module documentation.)
    pub fn mover_positions(&self) -> Vec<[f64; 2]> {
        self.mover_targets.iter().map(SonarTarget::centre).collect()
    }

    /// The underlying rapier world (read-only), for users who want other queries.
    pub fn physics(&self) -> &PhysicsWorld {
        &self.physics
    }
}
