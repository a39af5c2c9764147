//! Tabular Q-learning (Watkins), the learner of the Q-SR baseline.

use super::{QChangeSink, Step, Table, is_bounded, table_accessors, unbounded_update};
use crate::error::Result;

/// Tabular Q-learning: `Q(s,a) += α (r + γ max_b Q(s',b) − Q(s,a))`, with no bootstrap from a
/// true terminal (`terminal = true` means `s'` ends the episode, so its value is 0). The
/// step's `next_action` is ignored (off-policy).
///
/// ```
/// use ibsr_core::{QLearning, Step};
/// let mut learner = QLearning::new(2, 2, 0.5, 0.9)?;
/// // terminal: the target is just r
/// learner.update(&Step { state: 0, action: 1, reward: 10.0, next_state: 1, next_action: 0, terminal: true })?;
/// assert_eq!(learner.q()[1], 5.0);
/// # Ok::<(), ibsr_core::Error>(())
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct QLearning {
    table: Table,
}

impl QLearning {
    /// A learner over `n_states × n_actions` with step size `alpha` and discount `gamma`
    /// (both in `[0, 1]`), Q initialised to 0.
    pub fn new(n_states: usize, n_actions: usize, alpha: f64, gamma: f64) -> Result<Self> {
        Ok(QLearning {
            table: Table::new(n_states, n_actions, alpha, gamma)?,
        })
    }

    table_accessors!(QLearning);

    /// The update; it changes one entry, which is reported to `on_change` and `sink` alike
    /// (`NOTIFY` only matters to true online Sarsa's bulk changes).
    #[inline]
    fn update_impl<const NOTIFY: bool>(
        &mut self,
        step: &Step,
        mut on_change: impl FnMut(usize, usize, f64),
        sink: Option<&mut impl QChangeSink>,
    ) -> Result<()> {
        let t = &mut self.table;
        step.check(t.n_states, t.n_actions)?;
        let n = t.n_actions;
        let target = if step.terminal {
            step.reward
        } else {
            let row = &t.q[step.next_state * n..(step.next_state + 1) * n];
            step.reward + t.gamma * row.iter().copied().fold(f64::NEG_INFINITY, f64::max)
        };
        let x = step.state * n + step.action;
        let old = t.q[x];
        let new = old + t.alpha * (target - old);
        if !is_bounded(new) {
            return Err(unbounded_update(step.reward));
        }
        t.q[x] = new;
        t.abs_bound.0 = t.abs_bound.0.max(new.abs());
        on_change(step.state, step.action, new - old);
        if let Some(sink) = sink {
            sink.add(step.state, step.action, new - old);
        }
        Ok(())
    }

    /// Ends an episode. Q-learning keeps no per-episode state, so this does nothing; it
    /// exists so that every learner has the same life cycle.
    pub fn end_episode(&mut self) {}
}
