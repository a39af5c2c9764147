//! Pose estimation from a known map (docs/design.md §11): Monte Carlo localisation with the
//! 16 sonar cones and a likelihood-field sensor model.
//!
//! - [`DistanceField`]: the map's distance to the nearest obstacle on a raster (exact
//!   Euclidean distance transform), built once per map;
//! - [`LikelihoodField`]: the sensor model's log-likelihood per cell of that raster;
//! - [`MclMap`]: that field and the map's free space, built once per map and shared by its
//!   filters;
//! - [`Mcl`]: the particle filter (motion update with the odometry motion model of
//!   [`crate::odometry`], likelihood-field weighting, low-variance resampling, random
//!   particles injected for recovery), configured by [`MclConfig`].

mod distance_field;
mod likelihood_field;
mod mcl;

pub use distance_field::{DistanceField, MAX_FIELD_CELLS};
pub use likelihood_field::LikelihoodField;
pub use mcl::{
    DEFAULT_MOTION, FREE_SPACE_RANGES, MAX_ARC_POINTS, MAX_FREE_SPACE, MAX_PARTICLES, Mcl,
    MclConfig, MclMap, Spread,
};
