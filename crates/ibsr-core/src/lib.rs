//! # ibsr-core
//!
//! Tabular reinforcement learning for mobile-robot navigation: the TOSL-iBSR learner (true
//! online Sarsa(λ) with informed-biased softmax regression) and its baselines Q-SR and
//! TOSL-QBIASSR. Pure Rust: no Python, no physics.
#![warn(missing_docs)]

pub mod env;
pub mod error;
pub mod rng;
pub mod space;

pub use env::{Env, Transition};
pub use error::{Error, Result};
pub use rng::Rng;
pub use space::{Discretiser, StateSpace};
