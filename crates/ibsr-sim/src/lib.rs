//! # ibsr-sim
//!
//! A rapier2d Pioneer 3-DX with 16 sonar cones, the paper's two scenes, and the `grid` and
//! `wheels` navigation tasks implementing [`ibsr_core::Env`].
//!
//! Coordinates are metres in the scene frame (origin at the area's bottom-left corner, x
//! east, y north), headings radians counter-clockwise from east; see [`scene`].
#![warn(missing_docs)]

pub mod cells;
pub mod error;
pub mod grid_task;
mod io;
mod nav;
pub mod pose;
pub mod render;
pub mod reward;
pub mod robot;
pub mod rosmap;
pub mod scene;
mod shapes;
pub mod sonar;
pub mod wheels_task;
pub mod world;

pub use cells::CellGrid;
pub use error::{Result, SimError};
pub use grid_task::{GRID_ACTION_NAMES, GridTask, GridTaskConfig};
pub use nav::{front_groups, heading_sector};
pub use pose::Pose;
pub use render::{Image, Overlay, RenderOptions, render_rgb};
pub use reward::{RewardConfig, RewardKind};
pub use robot::WheelSpeeds;
pub use rosmap::{OccupancyMap, RosMapOptions};
pub use scene::{Goal, Obstacle, Scene, Start};
pub use sonar::SonarNoise;
pub use wheels_task::{WHEELS_ACTIONS, WheelsTask, WheelsTaskConfig};
pub use world::{PhysicsConfig, World};

/// rapier2d, re-exported so that users get the exact version ibsr-sim is built with
/// (and nalgebra as `rapier2d::na`).
pub use rapier2d;
