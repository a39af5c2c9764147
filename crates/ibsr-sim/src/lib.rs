//! # ibsr-sim
//!
//! A rapier2d Pioneer 3-DX with 16 sonar cones, the paper's two scenes, and the `grid` and
//! `wheels` navigation tasks implementing [`ibsr_core::Env`].
//!
//! - [`World`]: a scene's rapier world — static walls, the robot a dynamic body driven by
//!   wheel speeds ([`WheelSpeeds`], differential drive, exact per sub-step), never passing
//!   through walls; [`World::sonar`] reads the exact nearest obstacle in each 30° cone
//!   ([`sonar`]); [`Walls`]: a scene's static colliders, built once and shared by its worlds.
//! - [`Scene`]: TOML scene files, validated once when built ([`SceneParts`]), the built-in
//!   `maze4x4` and `scatter6x6`, ROS `map_server` maps ([`rosmap`]), generated `scatter`,
//!   `maze` and `office` scenes ([`generate()`], checked by [`passability`]), moving
//!   obstacles that follow the clock ([`movers`]: kinematic bodies the sonar sees and the
//!   robot collides with); [`CellGrid`]: the scene at the cell level.
//! - [`GridTask`] and [`WheelsTask`]: the two tasks (docs/design.md §6), configured by
//!   [`GridTaskConfig`] / [`WheelsTaskConfig`] ([`TaskConfig`]: serde, JSON overrides);
//!   rewards in [`reward`].
//! - [`TaskSpec`] and [`AnyTask`]: the task registry, every [`TaskKind`] behind one `Env`
//!   ([`task`]; the tasks of one spec share the scene's cells and walls);
//!   [`cells::gridworld_of_scene`]: core's grid world over a scene's cells.
//! - [`VecTask`]: many tasks stepped as one batch across cores, with Gymnasium's autoreset.
//! - [`odometry`] and [`localisation`]: noisy dead reckoning ([`OdometryNoise`],
//!   [`DeadReckoning`]) and Monte Carlo localisation ([`Mcl`]) in a known map; the tasks'
//!   [`PoseSource`] says which pose their learner sees ([`pose_source`]).
//! - [`render_rgb`]: pictures of a scene, the robot, its cones and a trajectory (RGB8, PNG).
//!
//! Coordinates are metres in the scene frame (origin at the area's bottom-left corner, x
//! east, y north), headings radians counter-clockwise from east; see [`scene`]. Poses convert
//! to and from nalgebra's `Isometry2<f64>` ([`rapier2d::na`], the nalgebra rapier uses).
//!
//! ```
//! use ibsr_core::Env;
//! use ibsr_sim::{GridTask, GridTaskConfig, Scene};
//!
//! let mut task = GridTask::new(Scene::builtin("maze4x4")?, GridTaskConfig::default())?;
//! let s = task.reset(42)?;
//! let mut costs = [0.0; 9];
//! task.heuristic(&mut costs); // I(s'_a): metres from each target cell centre to the goal
//! let t = task.step(0)?; // drive one cell east
//! assert!(t.next_state != s && !t.terminated);
//! let pose = task.pose(); // x, y, theta
//! let sonar: [f64; 16] = task.sonar();
//! assert!(pose.x > 1.2 && sonar.iter().all(|&r| (0.0..=1.0).contains(&r)));
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```
#![warn(missing_docs)]

pub mod cells;
pub mod config;
mod crowding;
pub mod error;
pub mod generate;
pub mod grid_task;
mod io;
pub mod localisation;
pub mod movers;
mod nav;
pub mod odometry;
mod parse_message;
pub mod passability;
mod pnm;
pub mod pose;
pub mod pose_source;
pub mod render;
pub mod reward;
pub mod robot;
pub mod rosmap;
pub mod scene;
mod shapes;
pub mod sonar;
mod statics;
mod target_grid;
pub mod task;
pub mod vec_task;
pub mod wheels_task;
pub mod world;

pub use cells::CellGrid;
pub use config::TaskConfig;
pub use error::{Result, SimError};
pub use generate::{GenerateOptions, SceneKind, generate};
pub use grid_task::{GRID_ACTION_NAMES, GoalRegion, GridTask, GridTaskConfig};
pub use localisation::{Mcl, MclConfig, MclMap};
pub use movers::{Mover, MoverMode, MoverShape};
pub use nav::{front_groups, heading_sector};
pub use odometry::{DeadReckoning, OdometryNoise};
pub use pose::Pose;
pub use pose_source::PoseSource;
pub use render::{Image, Overlay, RenderOptions, render_rgb};
pub use reward::{PenaltyCount, RewardConfig, RewardKind};
pub use robot::WheelSpeeds;
pub use rosmap::{MapMode, OccupancyMap, RosMapOptions};
pub use scene::{Goal, Obstacle, Scene, SceneParts, Start};
pub use sonar::SonarNoise;
pub use task::{AnyTask, BuildError, TaskKind, TaskSpec};
pub use vec_task::{MAX_ENVS, StepBuffers, VecTask};
pub use wheels_task::{WHEELS_ACTIONS, WheelsTask, WheelsTaskConfig};
pub use world::{PhysicsConfig, Walls, World};

/// rapier2d, re-exported so that users get the exact version ibsr-sim is built with
/// (and nalgebra as `rapier2d::na`).
pub use rapier2d;
