//! Tabular value learners (DESIGN.md §3.2): [`QLearning`] and exact [`TrueOnlineSarsa`].
//!
//! Both keep a row-major `n_states × n_actions` table of `f64` (`q[s * n_actions + a]`),
//! start from Q = 0 unless given an initial table ([`QLearning::with_q0`],
//! [`TrueOnlineSarsa::with_q0`]), and report every entry they change to an optional
//! callback (`update_with`), which is how [`crate::select::QBias`] stays in step with the
//! table without rescanning it.

pub mod q_learning;
pub mod true_online_sarsa;

pub use q_learning::QLearning;

/// Receives the table changes of a learner's update in bulk (faster than a per-entry
/// callback when an update changes many entries, as true online Sarsa does).
pub trait QChangeSink {
    /// `Q(states[j], actions[j])` grew by `scale · values[j]`, for every `j`.
    fn add_scaled(&mut self, states: &[u32], actions: &[u32], values: &[f64], scale: f64);
    /// `Q(state, action)` grew by `delta`.
    fn add(&mut self, state: usize, action: usize, delta: f64);
}
pub use true_online_sarsa::{NEGLIGIBLE_TRACE, TraceMode, TrueOnlineSarsa};

use crate::error::{Error, Result};
use crate::space::MAX_TABLE_ENTRIES;

/// Allocates a zeroed table of `n_states × n_actions` entries, or says why it cannot.
pub(crate) fn alloc_table(n_states: usize, n_actions: usize) -> Result<Vec<f64>> {
    let len = table_len(n_states, n_actions)?;
    let mut q = Vec::new();
    q.try_reserve_exact(len).map_err(|_| {
        Error::InvalidSize(format!(
            "a table of {n_states} × {n_actions} entries does not fit in memory"
        ))
    })?;
    q.resize(len, 0.0);
    Ok(q)
}

/// `n_states × n_actions`, checked: both at least 1, product at most [`MAX_TABLE_ENTRIES`].
pub(crate) fn table_len(n_states: usize, n_actions: usize) -> Result<usize> {
    if n_states == 0 {
        return Err(Error::InvalidSize("n_states must be at least 1".into()));
    }
    if n_actions == 0 {
        return Err(Error::InvalidSize("n_actions must be at least 1".into()));
    }
    n_states
        .checked_mul(n_actions)
        .filter(|&n| n <= MAX_TABLE_ENTRIES)
        .ok_or_else(|| {
            Error::InvalidSize(format!(
                "{n_states} states × {n_actions} actions exceed {MAX_TABLE_ENTRIES} table entries"
            ))
        })
}

/// Checks an initial table: the right length and only finite values.
pub(crate) fn check_q0(q0: &[f64], n_states: usize, n_actions: usize) -> Result<()> {
    let len = n_states * n_actions;
    if q0.len() != len {
        return Err(Error::ShapeMismatch {
            name: "q0",
            expected: format!("{len} values ({n_states} states × {n_actions} actions)"),
            actual: format!("{} values", q0.len()),
        });
    }
    if let Some(i) = q0.iter().position(|v| !v.is_finite()) {
        return Err(Error::invalid(
            "q0",
            q0[i],
            "every initial Q value must be finite",
        ));
    }
    Ok(())
}

/// Checks one transition's indices and reward against the table shape.
#[inline]
pub(crate) fn check_transition(
    n_states: usize,
    n_actions: usize,
    s: usize,
    a: usize,
    r: f64,
    s_next: usize,
) -> Result<()> {
    if s >= n_states {
        return Err(Error::StateOutOfRange { state: s, n_states });
    }
    if s_next >= n_states {
        return Err(Error::StateOutOfRange {
            state: s_next,
            n_states,
        });
    }
    if a >= n_actions {
        return Err(Error::ActionOutOfRange {
            action: a,
            n_actions,
        });
    }
    if !r.is_finite() {
        return Err(Error::invalid("reward", r, "must be finite"));
    }
    Ok(())
}

/// Either learner, for code (an [`crate::Agent`]) that picks one at run time.
#[derive(Debug, Clone, PartialEq)]
pub enum Learner {
    /// Q-learning.
    QLearning(QLearning),
    /// True online Sarsa(λ).
    TrueOnlineSarsa(TrueOnlineSarsa),
}

impl Learner {
    /// See [`QLearning::update`] / [`TrueOnlineSarsa::update`].
    #[inline]
    pub fn update(
        &mut self,
        s: usize,
        a: usize,
        r: f64,
        s_next: usize,
        a_next: usize,
        terminal: bool,
    ) -> Result<()> {
        match self {
            Learner::QLearning(l) => l.update(s, a, r, s_next, a_next, terminal),
            Learner::TrueOnlineSarsa(l) => l.update(s, a, r, s_next, a_next, terminal),
        }
    }

    /// See [`QLearning::update_with`] / [`TrueOnlineSarsa::update_with`].
    #[allow(clippy::too_many_arguments)]
    #[inline]
    pub fn update_with(
        &mut self,
        s: usize,
        a: usize,
        r: f64,
        s_next: usize,
        a_next: usize,
        terminal: bool,
        on_change: impl FnMut(usize, usize, f64),
    ) -> Result<()> {
        match self {
            Learner::QLearning(l) => l.update_with(s, a, r, s_next, a_next, terminal, on_change),
            Learner::TrueOnlineSarsa(l) => {
                l.update_with(s, a, r, s_next, a_next, terminal, on_change)
            }
        }
    }

    /// See [`QLearning::update_with_sink`] / [`TrueOnlineSarsa::update_with_sink`].
    #[allow(clippy::too_many_arguments)]
    #[inline]
    pub fn update_with_sink(
        &mut self,
        s: usize,
        a: usize,
        r: f64,
        s_next: usize,
        a_next: usize,
        terminal: bool,
        sink: &mut impl QChangeSink,
    ) -> Result<()> {
        match self {
            Learner::QLearning(l) => l.update_with_sink(s, a, r, s_next, a_next, terminal, sink),
            Learner::TrueOnlineSarsa(l) => {
                l.update_with_sink(s, a, r, s_next, a_next, terminal, sink)
            }
        }
    }

    /// Ends an episode (resets traces where there are any).
    pub fn end_episode(&mut self) {
        match self {
            Learner::QLearning(l) => l.end_episode(),
            Learner::TrueOnlineSarsa(l) => l.end_episode(),
        }
    }

    /// The table, row-major `n_states × n_actions`.
    #[inline]
    pub fn q(&self) -> &[f64] {
        match self {
            Learner::QLearning(l) => l.q(),
            Learner::TrueOnlineSarsa(l) => l.q(),
        }
    }

    /// Replaces the table (same shape, finite values).
    pub fn set_q(&mut self, q: Vec<f64>) -> Result<()> {
        match self {
            Learner::QLearning(l) => l.set_q(q),
            Learner::TrueOnlineSarsa(l) => l.set_q(q),
        }
    }

    /// Whether the update bootstraps from the next *chosen* action (Sarsa) rather than the
    /// greedy one: then `a_next` must be selected before the update.
    pub fn is_on_policy(&self) -> bool {
        matches!(self, Learner::TrueOnlineSarsa(_))
    }
}
