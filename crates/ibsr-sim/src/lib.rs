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
mod io;
pub mod pose;
pub mod robot;
pub mod scene;
mod shapes;
pub mod sonar;
pub mod world;

pub use cells::CellGrid;
pub use error::{Result, SimError};
pub use pose::Pose;
pub use robot::WheelSpeeds;
pub use scene::{Goal, Obstacle, Scene, Start};
pub use sonar::SonarNoise;
pub use world::{PhysicsConfig, World};

/// rapier2d, re-exported so that users get the exact version ibsr-sim is built with
/// (and nalgebra as `rapier2d::na`).
pub use rapier2d;
