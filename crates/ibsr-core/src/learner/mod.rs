//! Tabular value learners (docs/design.md §3.2): [`QLearning`] and exact [`TrueOnlineSarsa`].
//!
//! Both keep a row-major `n_states × n_actions` table of `f64` (`q[s * n_actions + a]`),
//! start from Q = 0 unless given an initial table ([`QLearning::with_q0`],
//! [`TrueOnlineSarsa::with_q0`]), learn one [`Step`] per update, and report every entry they
//! change to an optional callback (`update_with`) or [`QChangeSink`] (`update_with_sink`),
//! which is how [`crate::select::QBias`] stays in step with the table without rescanning it.

pub mod q_learning;
pub mod true_online_sarsa;

pub use q_learning::QLearning;
pub use true_online_sarsa::{NEGLIGIBLE_TRACE, TraceMode, TrueOnlineSarsa};

use crate::error::{Error, Result, check_unit_interval};
use crate::space::MAX_TABLE_ENTRIES;

/// One learning step: the agent took `action` in `state`, got `reward` and reached
/// `next_state`, where it chose `next_action` (used by on-policy learners, ignored by
/// Q-learning); `terminal` means `next_state` ends the episode (its value is taken as 0).
///
/// ```
/// use ibsr_core::{QLearning, Step};
/// let mut learner = QLearning::new(2, 2, 0.5, 0.9)?;
/// let step = Step { state: 0, action: 1, reward: 10.0, next_state: 1, next_action: 0, terminal: true };
/// learner.update(&step)?;
/// assert_eq!(learner.q()[1], 5.0);
/// # Ok::<(), ibsr_core::Error>(())
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Step {
    /// The state the action was taken in (`s`).
    pub state: usize,
    /// The action taken (`a`).
    pub action: usize,
    /// The reward of the step (`r`, finite).
    pub reward: f64,
    /// The state reached (`s'`).
    pub next_state: usize,
    /// The action chosen in `next_state` (`a'`).
    pub next_action: usize,
    /// `next_state` ends the episode: no bootstrap from it.
    pub terminal: bool,
}

impl Step {
    /// Checks `state`, `action`, `next_state` and `reward` against a table of `n_states ×
    /// n_actions` (`next_action` is the on-policy learner's to check).
    #[inline]
    pub(crate) fn check(&self, n_states: usize, n_actions: usize) -> Result<()> {
        for state in [self.state, self.next_state] {
            if state >= n_states {
                return Err(Error::StateOutOfRange { state, n_states });
            }
        }
        if self.action >= n_actions {
            return Err(Error::ActionOutOfRange {
                action: self.action,
                n_actions,
            });
        }
        if !self.reward.is_finite() {
            return Err(Error::invalid("reward", self.reward, "must be finite"));
        }
        Ok(())
    }
}

/// The largest magnitude a Q value may take: 2^992 (≈ 4.2·10^298). An update that would
/// take any Q value beyond it, or make it non-finite — a reward of 10^308, say — is rejected
/// with [`Error::InvalidParameter`] naming the reward, and leaves the learner unchanged.
/// The margin of 2^32 below `f64::MAX` keeps every sum of up to 2^28 table entries (the
/// Q-bias marginal sums, [`crate::space::MAX_TABLE_ENTRIES`]) and every difference of two Q
/// values finite.
pub const MAX_ABS_Q: f64 = f64::from_bits((1023 + 992) << 52);

/// The error of an update rejected because it would exceed [`MAX_ABS_Q`].
pub(crate) fn unbounded_update(reward: f64) -> Error {
    Error::invalid(
        "reward",
        reward,
        "the update would take a Q value beyond ±2^992 (learner::MAX_ABS_Q) or make it \
         non-finite; the learner is unchanged",
    )
}

/// Whether `v` is a Q value the learners accept: finite and within [`MAX_ABS_Q`].
#[inline]
pub(crate) fn is_bounded(v: f64) -> bool {
    v.abs() <= MAX_ABS_Q
}

/// An upper bound on the magnitude of some values, kept so that a check costs O(1) instead
/// of a pass over them. It is a cache, not state: two learners that differ only in their
/// bounds are equal.
#[derive(Debug, Clone, Copy, Default)]
pub(crate) struct Bound(pub(crate) f64);

impl PartialEq for Bound {
    fn eq(&self, _: &Self) -> bool {
        true
    }
}

/// Receives the table changes of a learner's update in bulk (faster than a per-entry
/// callback when an update changes many entries, as true online Sarsa does).
pub trait QChangeSink {
    /// `Q(states[j], actions[j])` grew by `scale · values[j]`, for every `j`.
    fn add_scaled(&mut self, states: &[u32], actions: &[u32], values: &[f64], scale: f64);
    /// `Q(state, action)` grew by `delta`.
    fn add(&mut self, state: usize, action: usize, delta: f64);
}

/// The table and the two parameters every tabular learner has: one implementation of
/// allocation, replacement and the shape/parameter accessors for both learners.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Table {
    pub(crate) n_states: usize,
    pub(crate) n_actions: usize,
    pub(crate) alpha: f64,
    pub(crate) gamma: f64,
    pub(crate) q: Vec<f64>,
    /// At least the largest `|Q|` of the table (never more than [`MAX_ABS_Q`] after a
    /// replacement; learners raise it as they write).
    pub(crate) abs_bound: Bound,
}

impl Table {
    /// A zeroed table of `n_states × n_actions` with step size `alpha` and discount `gamma`
    /// (both in `[0, 1]`), or why there cannot be one.
    pub(crate) fn new(n_states: usize, n_actions: usize, alpha: f64, gamma: f64) -> Result<Self> {
        check_unit_interval("alpha", alpha)?;
        check_unit_interval("gamma", gamma)?;
        let len = table_len(n_states, n_actions)?;
        Ok(Table {
            n_states,
            n_actions,
            alpha,
            gamma,
            q: zeroed(len, 0.0, "a table")?,
            abs_bound: Bound(0.0),
        })
    }

    /// Replaces the values (the right length, only finite values).
    pub(crate) fn set(&mut self, q: Vec<f64>) -> Result<()> {
        let (n_states, n_actions) = (self.n_states, self.n_actions);
        let len = n_states * n_actions;
        if q.len() != len {
            return Err(Error::ShapeMismatch {
                name: "q0",
                expected: format!("{len} values ({n_states} states × {n_actions} actions)"),
                actual: format!("{} values", q.len()),
            });
        }
        if let Some(&bad) = q.iter().find(|&&v| !is_bounded(v)) {
            return Err(Error::invalid(
                "q0",
                bad,
                "every initial Q value must be finite and within ±2^992 (learner::MAX_ABS_Q)",
            ));
        }
        self.abs_bound = Bound(q.iter().fold(0.0, |m, v| v.abs().max(m)));
        self.q = q;
        Ok(())
    }
}

/// `len` copies of `value` in a vector allocated without aborting on failure; `what` names
/// the allocation in the error.
pub(crate) fn zeroed<T: Clone>(len: usize, value: T, what: &str) -> Result<Vec<T>> {
    let mut v = Vec::new();
    v.try_reserve_exact(len).map_err(|_| {
        Error::InvalidSize(format!("{what} of {len} entries does not fit in memory"))
    })?;
    v.resize(len, value);
    Ok(v)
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

/// The accessors both learners share, written once over their `table` field.
macro_rules! table_accessors {
    ($learner:ident) => {
        /// Replaces the initial table (row-major `n_states × n_actions`, finite values within
        /// [`MAX_ABS_Q`](crate::learner::MAX_ABS_Q)).
        pub fn with_q0(mut self, q0: Vec<f64>) -> $crate::Result<Self> {
            self.table.set(q0)?;
            Ok(self)
        }

        /// The table, row-major `n_states × n_actions`.
        #[inline]
        pub fn q(&self) -> &[f64] {
            &self.table.q
        }

        /// Replaces the table in place (same shape, finite values within
        /// [`MAX_ABS_Q`](crate::learner::MAX_ABS_Q)); used when loading an agent.
        pub fn set_q(&mut self, q: Vec<f64>) -> $crate::Result<()> {
            self.table.set(q)
        }

        /// Number of states.
        pub fn n_states(&self) -> usize {
            self.table.n_states
        }

        /// Number of actions.
        pub fn n_actions(&self) -> usize {
            self.table.n_actions
        }

        /// Step size α.
        pub fn alpha(&self) -> f64 {
            self.table.alpha
        }

        /// Discount γ.
        pub fn gamma(&self) -> f64 {
            self.table.gamma
        }

        #[doc = concat!("[`", stringify!($learner), "::update`], reporting every change to `sink`.")]
        #[inline]
        pub fn update_with_sink(&mut self, step: &$crate::learner::Step, sink: &mut impl $crate::learner::QChangeSink) -> $crate::Result<()> {
            self.update_impl::<false>(step, |_, _, _| {}, Some(sink))
        }

        #[doc = concat!("[`", stringify!($learner), "::update`], calling `on_change(state, action, new − old)` for every table entry it changes.")]
        #[inline]
        pub fn update_with(
            &mut self,
            step: &$crate::learner::Step,
            on_change: impl FnMut(usize, usize, f64),
        ) -> $crate::Result<()> {
            self.update_impl::<true>(step, on_change, None::<&mut $crate::learner::NoSink>)
        }

        /// One update from `step`. A step whose update would take a Q value beyond
        /// [`MAX_ABS_Q`](crate::learner::MAX_ABS_Q) or make one non-finite is rejected with
        /// [`Error::InvalidParameter`](crate::Error::InvalidParameter) before anything is
        /// written: the learner is then unchanged.
        #[inline]
        pub fn update(&mut self, step: &$crate::learner::Step) -> $crate::Result<()> {
            self.update_impl::<false>(step, |_, _, _| {}, None::<&mut $crate::learner::NoSink>)
        }
    };
}
pub(crate) use table_accessors;

/// The sink of updates that report nothing.
pub(crate) struct NoSink;

impl QChangeSink for NoSink {
    fn add_scaled(&mut self, _: &[u32], _: &[u32], _: &[f64], _: f64) {}
    fn add(&mut self, _: usize, _: usize, _: f64) {}
}

/// Either learner, for code (an [`crate::Agent`]) that picks one at run time.
// An agent holds exactly one learner, so the unused space of the smaller variant costs
// nothing worth a box (and a box would change the variants' types in the public API).
#[allow(clippy::large_enum_variant)]
#[derive(Debug, Clone, PartialEq)]
pub enum Learner {
    /// Q-learning.
    QLearning(QLearning),
    /// True online Sarsa(λ).
    TrueOnlineSarsa(TrueOnlineSarsa),
}

/// Calls the same method on whichever learner `$self` holds.
macro_rules! on_learner {
    ($self:expr, $l:ident => $call:expr) => {
        match $self {
            Learner::QLearning($l) => $call,
            Learner::TrueOnlineSarsa($l) => $call,
        }
    };
}

impl Learner {
    /// See [`QLearning::update`] / [`TrueOnlineSarsa::update`].
    #[inline]
    pub fn update(&mut self, step: &Step) -> Result<()> {
        on_learner!(self, l => l.update(step))
    }

    /// See [`QLearning::update_with`] / [`TrueOnlineSarsa::update_with`].
    #[inline]
    pub fn update_with(
        &mut self,
        step: &Step,
        on_change: impl FnMut(usize, usize, f64),
    ) -> Result<()> {
        on_learner!(self, l => l.update_with(step, on_change))
    }

    /// See [`QLearning::update_with_sink`] / [`TrueOnlineSarsa::update_with_sink`].
    #[inline]
    pub fn update_with_sink(&mut self, step: &Step, sink: &mut impl QChangeSink) -> Result<()> {
        on_learner!(self, l => l.update_with_sink(step, sink))
    }

    /// Ends an episode (resets traces where there are any).
    pub fn end_episode(&mut self) {
        on_learner!(self, l => l.end_episode())
    }

    /// The table, row-major `n_states × n_actions`.
    #[inline]
    pub fn q(&self) -> &[f64] {
        on_learner!(self, l => l.q())
    }

    /// Replaces the table (same shape, finite values).
    pub fn set_q(&mut self, q: Vec<f64>) -> Result<()> {
        on_learner!(self, l => l.set_q(q))
    }

    /// Whether the update bootstraps from the next *chosen* action (Sarsa) rather than the
    /// greedy one: then `next_action` must be selected before the update.
    pub fn is_on_policy(&self) -> bool {
        matches!(self, Learner::TrueOnlineSarsa(_))
    }
}
