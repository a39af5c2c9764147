//! The interface between learners and tasks: a discrete-action, discrete-state environment.

use crate::error::Result;
use crate::space::StateSpace;

/// What one environment step returns.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Transition {
    /// The state index after the step.
    pub next_state: usize,
    /// The reward of the step.
    pub reward: f64,
    /// The goal was reached: a true terminal in the Markov sense (Gymnasium's `terminated`).
    /// The training loop decides what follows (latch, restart; see `train`).
    pub terminated: bool,
    /// The environment cut the episode short for a reason outside the task (a time limit):
    /// not a terminal state, so learners still bootstrap from `next_state`.
    pub truncated: bool,
    /// The robot's body touched an obstacle during the step.
    pub collision: bool,
}

/// A task with a discrete, factored state space and `n_actions()` discrete actions.
///
/// This is how ibsr's learners see a simulator (or any other task). Implementations must be
/// deterministic given the seed passed to [`Env::reset`].
pub trait Env {
    /// The factored state space the states returned by `reset`/`step` index into.
    fn state_space(&self) -> &StateSpace;

    /// Number of discrete actions.
    fn n_actions(&self) -> usize;

    /// Starts a new episode; all randomness of the episode derives from `seed`.
    /// Returns the initial state.
    fn reset(&mut self, seed: u64) -> Result<usize>;

    /// Executes `action` (an [`crate::Error::ActionOutOfRange`] if `action >= n_actions()`).
    fn step(&mut self, action: usize) -> Result<Transition>;

    /// The heuristic cost `I(s'_a)` of every action from the current state: the distance, in
    /// metres, from the predicted next position after action `a` to the goal
    /// (docs/design.md §3.3). `out.len() == n_actions()`.
    fn heuristic(&self, out: &mut [f64]);

    /// The robot's current position `(x, y)` in metres (for path length and trajectories).
    fn position(&self) -> [f64; 2];

    /// How far (m) the position the task's states and heuristic were read from lay from the
    /// true position after the last step, for a task that estimates its pose; `None` (the
    /// default) for one that sees the truth. The training loop averages it per episode.
    fn localisation_error(&self) -> Option<f64> {
        None
    }
}
