//! # ibsr-sim
//!
//! A rapier2d Pioneer 3-DX with 16 sonar cones, the paper's two scenes, and the `grid` and
//! `wheels` navigation tasks implementing [`ibsr_core::Env`].
#![warn(missing_docs)]
