//! Tabular Q-learning (Watkins), the learner of the Q-SR baseline.

use super::{QChangeSink, alloc_table, check_q0, check_transition};
use crate::error::{Result, check_unit_interval};

/// Tabular Q-learning: `Q(s,a) += α (r + γ max_b Q(s',b) − Q(s,a))`, with no bootstrap from a
/// true terminal (`terminal = true` means `s'` ends the episode, so its value is 0).
///
/// ```
/// use ibsr_core::learner::QLearning;
/// let mut learner = QLearning::new(2, 2, 0.5, 0.9)?;
/// learner.update(0, 1, 10.0, 1, 0, true)?; // terminal: target is just r
/// assert_eq!(learner.q()[1], 5.0);
/// # Ok::<(), ibsr_core::Error>(())
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct QLearning {
    n_states: usize,
    n_actions: usize,
    alpha: f64,
    gamma: f64,
    q: Vec<f64>,
}

impl QLearning {
    /// A learner over `n_states × n_actions` with step size `alpha` and discount `gamma`
    /// (both in `[0, 1]`), Q initialised to 0.
    pub fn new(n_states: usize, n_actions: usize, alpha: f64, gamma: f64) -> Result<Self> {
        check_unit_interval("alpha", alpha)?;
        check_unit_interval("gamma", gamma)?;
        let q = alloc_table(n_states, n_actions)?;
        Ok(QLearning {
            n_states,
            n_actions,
            alpha,
            gamma,
            q,
        })
    }

    /// Replaces the initial table (row-major `n_states × n_actions`, finite values).
    pub fn with_q0(mut self, q0: Vec<f64>) -> Result<Self> {
        check_q0(&q0, self.n_states, self.n_actions)?;
        self.q = q0;
        Ok(self)
    }

    /// One update from transition `(s, a, r, s_next)`; `a_next` is ignored (off-policy).
    pub fn update(
        &mut self,
        s: usize,
        a: usize,
        r: f64,
        s_next: usize,
        a_next: usize,
        terminal: bool,
    ) -> Result<()> {
        self.update_with(s, a, r, s_next, a_next, terminal, |_, _, _| {})
    }

    /// [`QLearning::update`], calling `on_change(state, action, new − old)` for the entry it
    /// changes.
    #[allow(clippy::too_many_arguments)]
    #[inline]
    pub fn update_with(
        &mut self,
        s: usize,
        a: usize,
        r: f64,
        s_next: usize,
        _a_next: usize,
        terminal: bool,
        mut on_change: impl FnMut(usize, usize, f64),
    ) -> Result<()> {
        check_transition(self.n_states, self.n_actions, s, a, r, s_next)?;
        let n = self.n_actions;
        let target = if terminal {
            r
        } else {
            let row = &self.q[s_next * n..(s_next + 1) * n];
            r + self.gamma * row.iter().copied().fold(f64::NEG_INFINITY, f64::max)
        };
        let x = s * n + a;
        let old = self.q[x];
        let new = old + self.alpha * (target - old);
        self.q[x] = new;
        on_change(s, a, new - old);
        Ok(())
    }

    /// [`QLearning::update`], reporting the change to `sink`.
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
        self.update_with(s, a, r, s_next, a_next, terminal, |st, ac, d| {
            sink.add(st, ac, d)
        })
    }

    /// Ends an episode. Q-learning keeps no per-episode state, so this does nothing; it
    /// exists so that every learner has the same life cycle.
    pub fn end_episode(&mut self) {}

    /// The table, row-major `n_states × n_actions`.
    pub fn q(&self) -> &[f64] {
        &self.q
    }

    /// Replaces the table in place (same shape, finite values); used when loading an agent.
    pub fn set_q(&mut self, q: Vec<f64>) -> Result<()> {
        check_q0(&q, self.n_states, self.n_actions)?;
        self.q = q;
        Ok(())
    }

    /// Number of states.
    pub fn n_states(&self) -> usize {
        self.n_states
    }

    /// Number of actions.
    pub fn n_actions(&self) -> usize {
        self.n_actions
    }

    /// Step size α.
    pub fn alpha(&self) -> f64 {
        self.alpha
    }

    /// Discount γ.
    pub fn gamma(&self) -> f64 {
        self.gamma
    }
}
