//! The Q-bias of QBIASSR (Martínez-Tenor et al. 2018; docs/design.md §3.3).
//!
//! For each input variable `x_i`, `SQ(s, x_i)` is the set of the `k_i` states that agree with
//! `s` on every input except `x_i` (`s` itself and unvisited states included), and
//!
//! ```text
//! bias(s, a) = (1/n) Σ_{i=1..n} (1/k_i) Σ_{ss ∈ SQ(s, x_i)} Q(ss, a)
//! ```
//!
//! The paper prints the sum as `i = 0..n` and the condition as `x_j(s) = x_j(s)`; both are
//! typos (there are `n` inputs, and the states must agree with `s` on the other inputs).

use crate::error::{Error, Result};
use crate::learner::QChangeSink;
use crate::space::StateSpace;

/// Inputs of at most this many values are summed directly from Q; larger ones use marginal
/// sums kept up to date on every Q change (see [`QBias`]).
pub const DEFAULT_NAIVE_MAX_SIZE: usize = 32;

fn check_table(space: &StateSpace, q: &[f64], n_actions: usize) -> Result<()> {
    let expected = space.n_states().checked_mul(n_actions);
    if n_actions == 0 || expected != Some(q.len()) {
        return Err(Error::ShapeMismatch {
            name: "q",
            expected: format!("{} states × {n_actions} actions", space.n_states()),
            actual: format!("{} values", q.len()),
        });
    }
    Ok(())
}

fn check_shapes(space: &StateSpace, q: &[f64], n_actions: usize, out: &[f64]) -> Result<()> {
    check_table(space, q, n_actions)?;
    if out.len() != n_actions {
        return Err(Error::ShapeMismatch {
            name: "out",
            expected: format!("{n_actions} values"),
            actual: format!("{} values", out.len()),
        });
    }
    Ok(())
}

/// `s` with `x_i` set to 0: the first state of `SQ(s, x_i)`.
#[inline]
fn base_state(state: usize, stride: usize, k: usize) -> usize {
    state - ((state / stride) % k) * stride
}

/// Adds `scale · Σ_{v} Q(base + v · stride, ·)` to `out`: the (scaled) sum over `SQ(s, x_i)`
/// when `base` is [`base_state`].
#[inline]
fn add_input_mean(
    q: &[f64],
    n_actions: usize,
    base: usize,
    stride: usize,
    k: usize,
    scale: f64,
    out: &mut [f64],
) {
    let mut acc = [0.0f64; 16];
    if n_actions <= acc.len() {
        let acc = &mut acc[..n_actions];
        for v in 0..k {
            let row = (base + v * stride) * n_actions;
            for (s, &qv) in acc.iter_mut().zip(&q[row..row + n_actions]) {
                *s += qv;
            }
        }
        for (o, s) in out.iter_mut().zip(acc.iter()) {
            *o += s * scale;
        }
    } else {
        for v in 0..k {
            let row = (base + v * stride) * n_actions;
            for (o, &qv) in out.iter_mut().zip(&q[row..row + n_actions]) {
                *o += qv * scale;
            }
        }
    }
}

/// The Q-bias of `state` by its definition: `Σ_i k_i · n_actions` reads of the table.
///
/// ```
/// use ibsr_core::{StateSpace, select::q_bias};
/// let space = StateSpace::new(vec![2, 2])?; // states (x1, x2): 0=(0,0) 1=(1,0) 2=(0,1) 3=(1,1)
/// let q = vec![1.0, 2.0, 3.0, 4.0]; // one action
/// let mut bias = [0.0];
/// q_bias(&space, &q, 1, 0, &mut bias)?;
/// // input 1 varies: states 0, 1 → mean 1.5; input 2 varies: states 0, 2 → mean 2
/// assert_eq!(bias[0], (1.5 + 2.0) / 2.0);
/// # Ok::<(), ibsr_core::Error>(())
/// ```
pub fn q_bias(
    space: &StateSpace,
    q: &[f64],
    n_actions: usize,
    state: usize,
    out: &mut [f64],
) -> Result<()> {
    check_shapes(space, q, n_actions, out)?;
    space.check_state(state)?;
    out.fill(0.0);
    let n = space.n_inputs() as f64;
    for (&k, &stride) in space.sizes().iter().zip(space.strides()) {
        let scale = 1.0 / (n * k as f64);
        add_input_mean(
            q,
            n_actions,
            base_state(state, stride, k),
            stride,
            k,
            scale,
            out,
        );
    }
    Ok(())
}

/// The most entries the marginal structures of one [`QBias`] hold together: a projection
/// entry per state and a sum per (projection, action), over every input summed by marginals.
/// Four full tables' worth ([`crate::space::MAX_TABLE_ENTRIES`] each): enough for two large
/// inputs of a maximal table, and it stops spaces with many inputs of size 1 (each of which
/// would need a table-sized structure under `bias_naive_max_size = 0`) from exhausting
/// memory one allocation at a time.
pub const MAX_MARGINAL_ENTRIES: usize = 4 * crate::space::MAX_TABLE_ENTRIES;

/// [`Error::InvalidSize`] if the marginal structures for `space` would exceed
/// [`MAX_MARGINAL_ENTRIES`]; checked before any of them is allocated.
fn check_marginal_size(space: &StateSpace, n_actions: usize, naive_max_size: usize) -> Result<()> {
    let mut total: usize = 0;
    for &k in space.sizes().iter().filter(|&&k| k > naive_max_size) {
        // Saturating: `n_actions` is not checked against the table yet (that needs `q`), so
        // n_states / k × n_actions may exceed usize; any such count is over the limit.
        total = total
            .saturating_add(space.n_states())
            .saturating_add((space.n_states() / k).saturating_mul(n_actions));
        if total > MAX_MARGINAL_ENTRIES {
            return Err(Error::InvalidSize(format!(
                "the Q-bias marginal sums of state space {:?} × {n_actions} actions would hold \
                 more than {MAX_MARGINAL_ENTRIES} entries (select::q_bias::MAX_MARGINAL_ENTRIES); \
                 raise bias_naive_max_size so that fewer inputs use marginal sums",
                space.sizes()
            )));
        }
    }
    Ok(())
}

/// Marginal sums of one large input: `sums[p · n_actions + a] = Σ_v Q(state(p, x_i = v), a)`
/// where `p` numbers the states with `x_i` removed.
#[derive(Debug, Clone, PartialEq)]
struct Marginal {
    input: usize,
    k: usize,
    /// `projection[s]` = `p` of state `s`.
    projection: Vec<u32>,
    sums: Vec<f64>,
}

/// The Q-bias, kept cheap per step.
///
/// For each input `i` with `k_i > naive_max_size`, the structure keeps the marginal sums
/// `Σ_v Q(s with x_i = v, ·)` of every projection and updates them on every Q change
/// ([`QBias::on_change`], O(1) per large input), so the bias of a state costs
/// `O(n · |A|)` instead of `O(k_i · |A|)` for that input. Inputs with few values are summed
/// directly from the table at query time, which is cheaper than maintaining them when a
/// learner changes many entries per step (true online Sarsa changes one entry per live trace).
/// So a query costs `O(|A| · (n + Σ_{k_i ≤ naive_max_size} k_i))` and a Q change costs
/// `O(number of large inputs)`: neither grows with the table size.
///
/// The sums are updated by the learners' deltas, so they agree with the table up to rounding;
/// [`QBias::resync`] recomputes them exactly.
#[derive(Debug, Clone, PartialEq)]
pub struct QBias {
    space: StateSpace,
    n_actions: usize,
    naive_max_size: usize,
    marginals: Vec<Marginal>,
    /// Per input: index into `marginals`, or `None` if summed from the table.
    marginal_of_input: Vec<Option<usize>>,
    /// Per input summed from the table: `base_state` of every state, precomputed (integer
    /// divisions would cost more than the sums); empty when the space is too large for it.
    bases: Vec<Vec<u32>>,
}

/// Base tables are precomputed for spaces of at most this many states (4 bytes per state and
/// small input).
const MAX_BASE_TABLE: usize = 1 << 22;

impl QBias {
    /// A bias structure for `space` and `n_actions`, initialised from table `q`, with the
    /// default threshold [`DEFAULT_NAIVE_MAX_SIZE`].
    pub fn new(space: &StateSpace, n_actions: usize, q: &[f64]) -> Result<Self> {
        Self::with_naive_max_size(space, n_actions, q, DEFAULT_NAIVE_MAX_SIZE)
    }

    /// As [`QBias::new`], summing inputs of at most `naive_max_size` values directly from Q
    /// (0: every input uses marginal sums; `usize::MAX`: none does).
    pub fn with_naive_max_size(
        space: &StateSpace,
        n_actions: usize,
        q: &[f64],
        naive_max_size: usize,
    ) -> Result<Self> {
        check_marginal_size(space, n_actions, naive_max_size)?;
        check_table(space, q, n_actions)?;
        let mut marginals = Vec::new();
        let mut marginal_of_input = Vec::with_capacity(space.n_inputs());
        for (i, &k) in space.sizes().iter().enumerate() {
            if k > naive_max_size {
                let n_proj = space.n_states() / k;
                let mut projection = Vec::new();
                projection
                    .try_reserve_exact(space.n_states())
                    .map_err(|_| {
                        Error::InvalidSize("Q-bias projection map does not fit in memory".into())
                    })?;
                let stride = space.strides()[i];
                projection.extend(
                    (0..space.n_states())
                        .map(|s| ((s % stride) + (s / (stride * k)) * stride) as u32),
                );
                let mut sums = Vec::new();
                sums.try_reserve_exact(n_proj * n_actions).map_err(|_| {
                    Error::InvalidSize("Q-bias marginal sums do not fit in memory".into())
                })?;
                sums.resize(n_proj * n_actions, 0.0);
                marginal_of_input.push(Some(marginals.len()));
                marginals.push(Marginal {
                    input: i,
                    k,
                    projection,
                    sums,
                });
            } else {
                marginal_of_input.push(None);
            }
        }
        let bases = (0..space.n_inputs())
            .map(|i| {
                let (k, stride) = (space.sizes()[i], space.strides()[i]);
                if marginal_of_input[i].is_none() && space.n_states() <= MAX_BASE_TABLE {
                    (0..space.n_states())
                        .map(|s| base_state(s, stride, k) as u32)
                        .collect()
                } else {
                    Vec::new()
                }
            })
            .collect();
        let mut bias = QBias {
            space: space.clone(),
            n_actions,
            naive_max_size,
            marginals,
            marginal_of_input,
            bases,
        };
        bias.resync(q)?;
        Ok(bias)
    }

    /// Recomputes every marginal sum from `q` (exact up to one summation's rounding).
    pub fn resync(&mut self, q: &[f64]) -> Result<()> {
        if q.len() != self.space.n_states() * self.n_actions {
            return Err(Error::ShapeMismatch {
                name: "q",
                expected: format!(
                    "{} states × {} actions",
                    self.space.n_states(),
                    self.n_actions
                ),
                actual: format!("{} values", q.len()),
            });
        }
        let n_actions = self.n_actions;
        for m in &mut self.marginals {
            m.sums.fill(0.0);
            for (s, &p) in m.projection.iter().enumerate() {
                let dst = p as usize * n_actions;
                for a in 0..n_actions {
                    m.sums[dst + a] += q[s * n_actions + a];
                }
            }
        }
        Ok(())
    }

    /// Tells the structure that `Q(state, action)` changed by `delta`. Indices are trusted
    /// (they come from a learner that has checked them).
    #[inline]
    pub fn on_change(&mut self, state: usize, action: usize, delta: f64) {
        for m in &mut self.marginals {
            let p = m.projection[state] as usize;
            m.sums[p * self.n_actions + action] += delta;
        }
    }

    /// The bias of `state` into `out` (`n_actions` values); `q` is the current table.
    #[inline]
    pub fn bias(&self, q: &[f64], state: usize, out: &mut [f64]) -> Result<()> {
        self.space.check_state(state)?;
        if out.len() != self.n_actions || q.len() != self.space.n_states() * self.n_actions {
            return Err(Error::ShapeMismatch {
                name: "out/q",
                expected: format!(
                    "{} actions over {} states",
                    self.n_actions,
                    self.space.n_states()
                ),
                actual: format!("{} values / {} values", out.len(), q.len()),
            });
        }
        out.fill(0.0);
        let n = self.space.n_inputs() as f64;
        for (i, (&k, &stride)) in self
            .space
            .sizes()
            .iter()
            .zip(self.space.strides())
            .enumerate()
        {
            let scale = 1.0 / (n * k as f64);
            match self.marginal_of_input[i] {
                None => {
                    let base = match self.bases[i].get(state) {
                        Some(&b) => b as usize,
                        None => base_state(state, stride, k),
                    };
                    add_input_mean(q, self.n_actions, base, stride, k, scale, out)
                }
                Some(mi) => {
                    let m = &self.marginals[mi];
                    debug_assert_eq!((m.input, m.k), (i, k));
                    let p = m.projection[state] as usize * self.n_actions;
                    for (o, &v) in out.iter_mut().zip(&m.sums[p..p + self.n_actions]) {
                        *o += v * scale;
                    }
                }
            }
        }
        Ok(())
    }

    /// Whether [`QBias::on_change`] does anything (some input uses marginal sums); when not,
    /// a learner need not report its changes.
    #[inline]
    pub fn tracks_changes(&self) -> bool {
        !self.marginals.is_empty()
    }

    /// The threshold below which inputs are summed directly from Q.
    pub fn naive_max_size(&self) -> usize {
        self.naive_max_size
    }

    /// Indices of the inputs that use marginal sums.
    pub fn incremental_inputs(&self) -> Vec<usize> {
        self.marginals.iter().map(|m| m.input).collect()
    }

    /// All marginal sums, input by input (for saving).
    pub fn marginal_sums(&self) -> Vec<&[f64]> {
        self.marginals.iter().map(|m| m.sums.as_slice()).collect()
    }

    /// Replaces the marginal sums with saved ones (same count and lengths, finite).
    pub fn restore_marginal_sums(&mut self, sums: &[Vec<f64>]) -> Result<()> {
        if sums.len() != self.marginals.len()
            || sums
                .iter()
                .zip(&self.marginals)
                .any(|(s, m)| s.len() != m.sums.len())
        {
            return Err(Error::ShapeMismatch {
                name: "marginal sums",
                expected: format!(
                    "{:?}",
                    self.marginals
                        .iter()
                        .map(|m| m.sums.len())
                        .collect::<Vec<_>>()
                ),
                actual: format!("{:?}", sums.iter().map(Vec::len).collect::<Vec<_>>()),
            });
        }
        if sums.iter().flatten().any(|v| !v.is_finite()) {
            return Err(Error::invalid(
                "marginal sums",
                "non-finite",
                "must be finite",
            ));
        }
        for (m, s) in self.marginals.iter_mut().zip(sums) {
            m.sums.copy_from_slice(s);
        }
        Ok(())
    }
}

/// The marginal sums follow a learner's bulk change reports.
impl QChangeSink for QBias {
    #[inline]
    fn add_scaled(&mut self, states: &[u32], actions: &[u32], values: &[f64], scale: f64) {
        let n_actions = self.n_actions;
        for m in &mut self.marginals {
            // Local slices keep the loop tight (no reloads through `self`).
            let projection = &m.projection[..];
            let sums = &mut m.sums[..];
            for ((&st, &ac), &v) in states.iter().zip(actions).zip(values) {
                sums[projection[st as usize] as usize * n_actions + ac as usize] += scale * v;
            }
        }
    }

    #[inline]
    fn add(&mut self, state: usize, action: usize, delta: f64) {
        self.on_change(state, action, delta);
    }
}
