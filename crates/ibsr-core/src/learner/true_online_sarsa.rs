//! Tabular true online Sarsa(λ) with dutch traces (van Seijen et al., JMLR 17, 2016), the
//! learner of TOSL-QBIASSR and TOSL-iBSR.

use std::collections::VecDeque;

use super::{
    Bound, MAX_ABS_Q, QChangeSink, Step, Table, is_bounded, table_accessors, unbounded_update,
    zeroed,
};
use crate::error::{Error, Result, check_unit_interval};

/// Below this, an exact-mode trace is dropped from the active set.
///
/// A trace `e < 1e-16` (half the relative precision of an `f64`) can add at most
/// `α · |δ + Q − Q_old| · 1e-16 / (1 − γλ)` to its entry over the rest of the episode — the
/// size of the rounding error that the entry's own sum already carries. Dropping it is what
/// keeps the per-step cost bounded by the trace lifetime (≈ 175–183 steps at γλ = 0.81:
/// negligible traces are removed every 8 updates) instead of growing with the number of
/// entries visited; the tests check that the result agrees with the dense linear algorithm
/// to 1e-12.
pub const NEGLIGIBLE_TRACE: f64 = 1e-16;

/// How eligibility traces are kept.
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case", deny_unknown_fields)]
pub enum TraceMode {
    /// The algorithm exactly as written: every trace decays by γλ and updates its entry until
    /// it is negligible ([`NEGLIGIBLE_TRACE`]). The default.
    #[default]
    Exact,
    /// The reference framework's truncation (RL-ROBOT): after each update, traces `≤ min_trace`
    /// are zeroed, and so are the traces of every state that is not among the `max_states`
    /// most recently visited distinct states. Faster, but no longer true online Sarsa(λ).
    Truncated {
        /// How many of the most recently visited distinct states keep their traces (≥ 1).
        max_states: usize,
        /// Traces at or below this value are zeroed (finite, ≥ 0).
        min_trace: f64,
    },
}

impl TraceMode {
    /// The reference framework's setting: the 21 most recent states, traces ≤ 0.01 zeroed
    /// (21 = ⌊ln 0.01 / ln 0.81⌋, the age at which a trace falls below 0.01 at γλ = 0.81).
    pub const REFERENCE: TraceMode = TraceMode::Truncated {
        max_states: 21,
        min_trace: 0.01,
    };

    /// Checks the parameters of a truncated mode.
    pub fn validate(&self) -> Result<()> {
        if let TraceMode::Truncated {
            max_states,
            min_trace,
        } = *self
        {
            if max_states == 0 {
                return Err(Error::invalid("max_states", 0, "must be at least 1"));
            }
            crate::error::check_non_negative("min_trace", min_trace)?;
        }
        Ok(())
    }
}

/// The live traces, structure-of-arrays so that the decay loop vectorises.
#[derive(Debug, Clone, PartialEq, Default)]
struct Traces {
    /// Flat table index `s · n_actions + a` of each trace.
    index: Vec<usize>,
    /// Its state (for change callbacks) ...
    state: Vec<u32>,
    /// ... and action.
    action: Vec<u32>,
    /// Its value.
    value: Vec<f64>,
}

impl Traces {
    fn len(&self) -> usize {
        self.index.len()
    }

    fn push(&mut self, index: usize, state: usize, action: usize, value: f64) {
        self.index.push(index);
        self.state.push(state as u32);
        self.action.push(action as u32);
        self.value.push(value);
    }

    fn swap_remove(&mut self, j: usize) -> usize {
        self.state.swap_remove(j);
        self.action.swap_remove(j);
        self.value.swap_remove(j);
        self.index.swap_remove(j)
    }

    fn clear(&mut self) {
        self.index.clear();
        self.state.clear();
        self.action.clear();
        self.value.clear();
    }
}

/// Exact mode drops negligible traces every this many updates (they keep updating their
/// entries, by less than [`NEGLIGIBLE_TRACE`] each, until then).
const COMPACT_EVERY: u32 = 8;

/// Sentinel of `slot_of` for "no active trace".
const NO_SLOT: u32 = u32::MAX;

/// Tabular true online Sarsa(λ) (dutch traces), per step with `Q_t` read before the update:
///
/// ```text
/// δ = r + γ Q_t(s',a') − Q_t(s,a)            (Q_t(s',a') = 0 if s' is terminal)
/// e(x) ← γλ e(x) for every x ≠ (s,a);   e(s,a) ← (1−α) γλ e(s,a) + 1
/// Q(x) += α (δ + Q_t(s,a) − Q_old) e(x) for every x;   Q(s,a) −= α (Q_t(s,a) − Q_old)
/// Q_old ← Q_t(s',a')
/// ```
///
/// which is the linear algorithm of van Seijen et al. (2016) with one-hot features. Only the
/// non-zero traces are stored (a compact list plus a slot map), so a step costs time in
/// proportion to the number of live traces, never to the table size. With λ = 0 it is
/// one-step Sarsa. Traces and `Q_old` are reset by [`TrueOnlineSarsa::end_episode`].
///
/// ```
/// use ibsr_core::{Step, TrueOnlineSarsa};
/// let mut learner = TrueOnlineSarsa::new(3, 2, 0.5, 1.0, 1.0)?;
/// learner.update(&Step { state: 0, action: 0, reward: 0.0, next_state: 1, next_action: 1, terminal: false })?;
/// // the reward reaches (0, 0) through its trace
/// learner.update(&Step { state: 1, action: 1, reward: 1.0, next_state: 2, next_action: 0, terminal: true })?;
/// assert!(learner.q()[0] > 0.0);
/// learner.end_episode();
/// # Ok::<(), ibsr_core::Error>(())
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct TrueOnlineSarsa {
    table: Table,
    lambda: f64,
    mode: TraceMode,
    q_old: f64,
    traces: Traces,
    /// Updates since the last removal of negligible traces (exact mode).
    since_compaction: u32,
    /// `slot_of[x]` = position of entry x's trace in `traces`, or [`NO_SLOT`].
    slot_of: Vec<u32>,
    /// Truncated mode: the most recently visited distinct states, most recent first.
    recent: VecDeque<usize>,
    /// At least the largest `|trace|` (0 without traces).
    trace_bound: Bound,
}

impl TrueOnlineSarsa {
    /// A learner with step size `alpha`, discount `gamma` and trace decay `lambda` (all in
    /// `[0, 1]`), exact traces, Q initialised to 0.
    pub fn new(
        n_states: usize,
        n_actions: usize,
        alpha: f64,
        gamma: f64,
        lambda: f64,
    ) -> Result<Self> {
        let table = Table::new(n_states, n_actions, alpha, gamma)?;
        check_unit_interval("lambda", lambda)?;
        let len = table.q.len();
        if len > NO_SLOT as usize {
            return Err(Error::InvalidSize(format!(
                "{len} table entries exceed the {} that true online Sarsa's trace map indexes",
                NO_SLOT
            )));
        }
        let slot_of = zeroed(len, NO_SLOT, "a trace map")?;
        Ok(TrueOnlineSarsa {
            table,
            lambda,
            mode: TraceMode::Exact,
            q_old: 0.0,
            traces: Traces::default(),
            since_compaction: 0,
            slot_of,
            recent: VecDeque::new(),
            trace_bound: Bound(0.0),
        })
    }

    /// Selects how traces are kept (see [`TraceMode`]); [`TraceMode::Exact`] by default.
    pub fn with_trace_mode(mut self, mode: TraceMode) -> Result<Self> {
        mode.validate()?;
        self.mode = mode;
        self.end_episode();
        Ok(self)
    }

    table_accessors!(TrueOnlineSarsa);

    /// The update; `NOTIFY = false` skips the per-entry bookkeeping of `on_change`.
    #[inline]
    fn update_impl<const NOTIFY: bool>(
        &mut self,
        step: &Step,
        mut on_change: impl FnMut(usize, usize, f64),
        mut sink: Option<&mut impl QChangeSink>,
    ) -> Result<()> {
        let Step {
            state: s,
            action: a,
            reward: r,
            next_state: s_next,
            next_action: a_next,
            terminal,
        } = *step;
        let n = self.table.n_actions;
        step.check(self.table.n_states, n)?;
        if a_next >= n {
            return Err(Error::ActionOutOfRange {
                action: a_next,
                n_actions: n,
            });
        }
        let (alpha, gamma) = (self.table.alpha, self.table.gamma);
        let x = s * n + a;
        let q_sa = self.table.q[x];
        let q_next = if terminal {
            0.0
        } else {
            self.table.q[s_next * n + a_next]
        };
        let delta = r + gamma * q_next - q_sa;
        let decay = gamma * self.lambda;
        let rate = alpha * (delta + q_sa - self.q_old);

        let slot = self.slot_of[x];
        let trace_x = match slot {
            NO_SLOT => 0.0,
            slot => self.traces.value[slot as usize],
        };
        let visited_value = (1.0 - alpha) * decay * trace_x + 1.0;
        let corrected_x = self.check_bounded(
            q_sa,
            trace_x,
            visited_value,
            rate,
            decay,
            r,
            slot != NO_SLOT,
        )?;
        // The visited entry gets a trace slot (value 0 if new: its dutch update gives 1).
        let visited = match slot {
            NO_SLOT => {
                self.slot_of[x] = self.traces.len() as u32;
                self.traces.push(x, s, a, 0.0);
                self.traces.len() - 1
            }
            slot => slot as usize,
        };
        // Every other entry grew by at most |rate| times its decayed trace; the visited one
        // is now exactly `corrected_x` (see `check_bounded`).
        self.table.abs_bound.0 = (self.table.abs_bound.0
            + rate.abs() * (self.trace_bound.0 * decay))
            .max(corrected_x.abs());
        self.trace_bound.0 = (self.trace_bound.0 * decay).max(visited_value);
        // Local slices: stores into the table then cannot alias the learner's fields, so the
        // compiler keeps pointers and lengths in registers.
        let q = &mut self.table.q[..];
        let t = &mut self.traces;
        // One pass: decay every trace and add its share of the TD error to its entry; the
        // visited trace, decayed like the others here, then gets its dutch value and the
        // difference of its share.
        if NOTIFY {
            for (((&i, v), &st), &ac) in t
                .index
                .iter()
                .zip(t.value.iter_mut())
                .zip(&t.state)
                .zip(&t.action)
            {
                *v *= decay;
                let old = q[i];
                let new = old + rate * *v;
                q[i] = new;
                on_change(st as usize, ac as usize, new - old);
            }
        } else {
            for (&i, v) in t.index.iter().zip(t.value.iter_mut()) {
                *v *= decay;
                q[i] += rate * *v;
            }
        }
        let decayed = t.value[visited];
        t.value[visited] = visited_value;
        let old = q[x];
        let new = old + rate * (visited_value - decayed);
        q[x] = new;
        on_change(s, a, new - old);
        if let Some(sink) = sink.as_deref_mut() {
            // Every entry has now grown by rate · (its current trace), up to rounding.
            sink.add_scaled(&t.state, &t.action, &t.value, rate);
        }
        // The correction of the visited entry.
        let old = self.table.q[x];
        let new = old - alpha * (q_sa - self.q_old);
        self.table.q[x] = new;
        on_change(s, a, new - old);
        if let Some(sink) = sink {
            sink.add(s, a, new - old);
        }
        self.q_old = q_next;

        match self.mode {
            TraceMode::Exact => {
                self.since_compaction += 1;
                if self.since_compaction >= COMPACT_EVERY {
                    self.since_compaction = 0;
                    self.drop_traces_below(NEGLIGIBLE_TRACE);
                }
            }
            TraceMode::Truncated {
                max_states,
                min_trace,
            } => {
                // `≤ min_trace` is zeroed: keep only values above it.
                self.drop_traces_below(next_up(min_trace));
                self.truncate_to_recent(s, max_states);
            }
        }
        Ok(())
    }

    /// The value the visited entry ends the update with, if no Q value the update writes
    /// would exceed [`MAX_ABS_Q`] or be non-finite; otherwise the error, before anything is
    /// written. The visited entry's three successive values are computed exactly as the
    /// update computes them; every other entry grows by `rate · (its trace · decay)`, which
    /// the bounds of the table and the traces cover in O(1) — only near the limit (within a
    /// factor 2, which also absorbs the rounding of the bounds) is each entry computed.
    #[allow(clippy::too_many_arguments)]
    fn check_bounded(
        &self,
        q_sa: f64,
        trace_x: f64,
        visited_value: f64,
        rate: f64,
        decay: f64,
        reward: f64,
        has_trace: bool,
    ) -> Result<f64> {
        let decayed = trace_x * decay;
        let looped = if has_trace {
            q_sa + rate * decayed
        } else {
            // A new slot joins the decay pass with trace 0.
            q_sa + rate * 0.0
        };
        let dutch = looped + rate * (visited_value - decayed);
        let corrected = dutch - self.table.alpha * (q_sa - self.q_old);
        if !(is_bounded(looped) && is_bounded(dutch) && is_bounded(corrected)) {
            return Err(unbounded_update(reward));
        }
        let others = self.table.abs_bound.0 + rate.abs() * (self.trace_bound.0 * decay);
        if others <= MAX_ABS_Q / 2.0 {
            return Ok(corrected);
        }
        let q = &self.table.q;
        let t = &self.traces;
        if t.index
            .iter()
            .zip(&t.value)
            .all(|(&i, &v)| is_bounded(q[i] + rate * (v * decay)))
        {
            Ok(corrected)
        } else {
            Err(unbounded_update(reward))
        }
    }

    /// Removes every trace whose value is below `floor`.
    fn drop_traces_below(&mut self, floor: f64) {
        let mut j = self.traces.len();
        while j > 0 {
            j -= 1;
            if self.traces.value[j] < floor {
                self.remove_trace(j);
            }
        }
    }

    /// Truncated mode: `s` becomes the most recent state; traces of states pushed out of the
    /// `max_states` most recent are zeroed.
    fn truncate_to_recent(&mut self, s: usize, max_states: usize) {
        if let Some(pos) = self.recent.iter().position(|&r| r == s) {
            self.recent.remove(pos);
        }
        self.recent.push_front(s);
        while self.recent.len() > max_states {
            let evicted = self.recent.pop_back().expect("recent is non-empty");
            let mut j = self.traces.len();
            while j > 0 {
                j -= 1;
                if self.traces.state[j] as usize == evicted {
                    self.remove_trace(j);
                }
            }
        }
    }

    #[inline]
    fn remove_trace(&mut self, j: usize) {
        let removed = self.traces.swap_remove(j);
        self.slot_of[removed] = NO_SLOT;
        if let Some(&moved) = self.traces.index.get(j) {
            self.slot_of[moved] = j as u32;
        }
    }

    /// Ends an episode: all traces and `Q_old` return to 0 (Q is kept).
    pub fn end_episode(&mut self) {
        for &i in &self.traces.index {
            self.slot_of[i] = NO_SLOT;
        }
        self.traces.clear();
        self.since_compaction = 0;
        self.recent.clear();
        self.q_old = 0.0;
        self.trace_bound = Bound(0.0);
    }

    /// The trace of table entry `state · n_actions + action` (0 if not active).
    pub fn trace(&self, state: usize, action: usize) -> f64 {
        match self.slot_of.get(state * self.table.n_actions + action) {
            Some(&slot) if slot != NO_SLOT => self.traces.value[slot as usize],
            _ => 0.0,
        }
    }

    /// The live traces as `(flat index, value)`, in storage order.
    pub fn active_traces(&self) -> impl Iterator<Item = (usize, f64)> + '_ {
        self.traces
            .index
            .iter()
            .copied()
            .zip(self.traces.value.iter().copied())
    }

    /// Number of live traces (the per-step cost is proportional to it).
    pub fn n_active_traces(&self) -> usize {
        self.traces.len()
    }

    /// `Q_old`: the value `Q_t(s', a')` of the previous update (0 at an episode start).
    pub fn q_old(&self) -> f64 {
        self.q_old
    }

    /// Truncated mode: the most recent distinct states, most recent first.
    pub fn recent_states(&self) -> impl Iterator<Item = usize> + '_ {
        self.recent.iter().copied()
    }

    /// Exact mode: updates since negligible traces were last dropped (part of the
    /// within-episode state: it decides when the next drop happens).
    pub fn compaction_phase(&self) -> u32 {
        self.since_compaction
    }

    /// Restores the within-episode state saved from [`TrueOnlineSarsa::active_traces`],
    /// [`TrueOnlineSarsa::q_old`], [`TrueOnlineSarsa::recent_states`] and
    /// [`TrueOnlineSarsa::compaction_phase`] (used by loading).
    pub fn restore_episode_state(
        &mut self,
        q_old: f64,
        traces: &[(usize, f64)],
        recent: &[usize],
        compaction_phase: u32,
    ) -> Result<()> {
        if compaction_phase >= COMPACT_EVERY {
            return Err(Error::invalid(
                "compaction_phase",
                compaction_phase,
                "must be below the compaction period 8",
            ));
        }
        if !is_bounded(q_old) {
            return Err(Error::invalid(
                "q_old",
                q_old,
                "must be finite and within ±2^992 (learner::MAX_ABS_Q)",
            ));
        }
        self.end_episode();
        for &(index, value) in traces {
            if index >= self.table.q.len() || self.slot_of[index] != NO_SLOT {
                self.end_episode();
                return Err(Error::invalid(
                    "trace index",
                    index,
                    "must be a distinct table index",
                ));
            }
            if !value.is_finite() {
                self.end_episode();
                return Err(Error::invalid("trace value", value, "must be finite"));
            }
            self.slot_of[index] = self.traces.len() as u32;
            let n = self.table.n_actions;
            self.traces.push(index, index / n, index % n, value);
            self.trace_bound.0 = self.trace_bound.0.max(value.abs());
        }
        for &s in recent {
            if s >= self.table.n_states {
                self.end_episode();
                return Err(Error::StateOutOfRange {
                    state: s,
                    n_states: self.table.n_states,
                });
            }
            self.recent.push_back(s);
        }
        self.q_old = q_old;
        self.since_compaction = compaction_phase;
        Ok(())
    }

    /// Trace decay λ.
    pub fn lambda(&self) -> f64 {
        self.lambda
    }

    /// How traces are kept.
    pub fn trace_mode(&self) -> TraceMode {
        self.mode
    }
}

/// The smallest `f64` greater than `x` (for finite, non-negative `x`).
fn next_up(x: f64) -> f64 {
    if x == 0.0 {
        f64::from_bits(1)
    } else {
        f64::from_bits(x.to_bits() + 1)
    }
}
