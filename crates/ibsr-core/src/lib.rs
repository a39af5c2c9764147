//! # ibsr-core
//!
//! Tabular reinforcement learning for mobile-robot navigation: the TOSL-iBSR learner (true
//! online Sarsa(λ) with informed-biased softmax regression) and its baselines Q-SR and
//! TOSL-QBIASSR. Pure Rust: no Python, no physics.
//!
//! - [`StateSpace`], [`Discretiser`]: factored discrete states (first variable fastest).
//! - [`learner`]: [`QLearning`] and exact [`TrueOnlineSarsa`] (dutch traces, sparse storage;
//!   the reference framework's truncation only as [`TraceMode::Truncated`]), learning one
//!   [`Step`] at a time.
//! - [`select`]: Boltzmann, the Q-bias (naive and incremental), low-reward-loop evasion, and
//!   informed-biased selection with annealing.
//! - [`Agent`], [`AgentConfig`]: the three agents of the comparison with the paper's defaults;
//!   the action selector is a typed [`Selector`].
//! - [`Env`], [`train()`], [`run_many`]: the task interface, the training loop of the paper's
//!   protocol (goal latch, restart), and independent seeded runs in parallel.
//! - [`evaluate()`]: episodes of a trained agent without learning.
//! - [`files`]: atomic file replacement and bounded reads of regular files (no hang on a
//!   FIFO or device), shared with ibsr-sim.
//! - [`gridworld::GridWorld`]: a small grid task for tests and quick experiments, with the
//!   9 [`moves`] that ibsr-sim's grid task shares.
//!
//! Train TOSL-iBSR on a grid world whose straight line to the goal is blocked:
//!
//! ```
//! use ibsr_core::{Agent, AgentConfig, Env, TrainConfig, gridworld::GridWorld, train};
//!
//! let mut env = GridWorld::parse("\
//! .....G
//! ..###.
//! ......
//! S.....")?;
//! let mut agent = Agent::new(&AgentConfig::tosl_ibsr(), env.state_space(), env.n_actions(), 1)?;
//! let config = TrainConfig { episodes: 4, steps_per_episode: 300, ..TrainConfig::paper() };
//! let record = train(&mut env, &mut agent, &config, 1)?;
//! assert!(record.episode_stats.iter().all(|e| e.goal_reached));
//! println!("average reward at the end of each episode: {:?}",
//!          record.episode_stats.iter().map(|e| e.final_average_reward).collect::<Vec<_>>());
//! # Ok::<(), ibsr_core::Error>(())
//! ```
//!
//! ## Paper ambiguities and how they are resolved here
//! - The Q-bias sum runs over `i = 1..n` and the states of `SQ(s, x_i)` agree with `s` on every
//!   input except `x_i` (the paper prints `i = 0..n` and `x_j(s) = x_j(s)`): [`select::q_bias()`].
//! - The informed term is *subtracted* by default (a remaining distance is a cost) with a weight
//!   `w` because Q and metres have different scales; the printed `+ I` is
//!   [`select::HeuristicSign::PaperLiteral`].
//! - The paper's argmax over softmax probabilities ignores the temperature; the default draws
//!   from the annealed softmax, [`select::Selection::Argmax`] is the literal reading.
//! - True online Sarsa is exact (up to dropping traces below [`learner::NEGLIGIBLE_TRACE`]);
//!   the reference framework's truncation is an explicit option.
//! - LRLE details (window, ratio, cap) follow the reference framework: [`select::Lrle`].
//! - The goal latch, restart and truncation handling of the training loop: [`train::GoalMode`].
#![warn(missing_docs)]

pub mod agent;
pub mod clock;
pub mod env;
pub mod error;
pub mod evaluate;
pub mod files;
pub mod gridworld;
pub mod learner;
pub mod moves;
pub mod persist;
pub mod rng;
pub mod select;
pub mod space;
pub mod train;

pub use agent::{Agent, AgentConfig, LearnerKind, Selector, SelectorKind};
pub use env::{Env, Transition};
pub use error::{Error, Result};
pub use evaluate::{Episode, Policy, evaluate};
pub use learner::{QLearning, Step, TraceMode, TrueOnlineSarsa};
pub use rng::Rng;
pub use space::{Discretiser, StateSpace};
pub use train::{
    GoalMode, RangeOutcome, RunRecord, TrainConfig, run_many, run_range_cancellable,
    run_range_interruptible, run_range_with_progress, train, train_cancellable,
};
