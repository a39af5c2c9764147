//! `ibsr.QLearning` and `ibsr.TrueOnlineSarsa`: the tabular learners, one update per call.

use ibsr_core::Step;
use ibsr_core::learner::{QLearning, TraceMode, TrueOnlineSarsa};
use numpy::PyArray2;
use pyo3::prelude::*;

use crate::convert::{
    Flag, Float, Int, Text, action_index, count, f64_table, index_below, state_index,
    table_to_numpy,
};
use crate::errors::{IntoPyResult, Kind, new_err};

/// The transition arguments shared by both learners and `Agent.learn`, checked and
/// converted into a core [`Step`].
pub fn step(
    n_states: usize,
    n_actions: usize,
    (state, action, reward, next_state, next_action, terminal): (Int, Int, Float, Int, Int, Flag),
) -> PyResult<Step> {
    Ok(Step {
        state: state_index(&state, n_states)?,
        action: action_index(&action, n_actions)?,
        reward: reward.get("reward")?,
        next_state: index_below(
            "next_state",
            &next_state,
            n_states,
            Kind::StateOutOfRange,
            "states",
        )?,
        next_action: index_below(
            "next_action",
            &next_action,
            n_actions,
            Kind::ActionOutOfRange,
            "actions",
        )?,
        terminal: terminal.get("terminal")?,
    })
}

/// The Python methods both learner classes share (pyo3 takes one `#[pymethods]` block per
/// class, so the common part is written once here and each class adds its own `$extra`).
macro_rules! learner_methods {
    ($class:ident, $update_doc:literal, $end_doc:literal, { $($extra:tt)* }) => {
        #[pymethods]
        impl $class {
            #[doc = $update_doc]
            #[pyo3(signature = (state, action, reward, next_state, next_action, terminal))]
            fn update(
                &mut self,
                state: Int,
                action: Int,
                reward: Float,
                next_state: Int,
                next_action: Int,
                terminal: Flag,
            ) -> PyResult<()> {
                let step = step(
                    self.inner.n_states(),
                    self.inner.n_actions(),
                    (state, action, reward, next_state, next_action, terminal),
                )?;
                self.inner.update(&step).py()
            }

            #[doc = $end_doc]
            fn end_episode(&mut self) {
                self.inner.end_episode();
            }

            /// The Q table as a new float64 array of shape (n_states, n_actions).
            ///
            /// Assigning an array of that shape (finite values) replaces the table.
            #[getter]
            fn q<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
                table_to_numpy(
                    py,
                    self.inner.q(),
                    self.inner.n_states(),
                    self.inner.n_actions(),
                )
            }

            #[setter]
            fn set_q(&mut self, q: &Bound<'_, PyAny>) -> PyResult<()> {
                let table = f64_table("q", q, self.inner.n_states(), self.inner.n_actions())?;
                self.inner.set_q(table).py()
            }

            /// Number of states.
            #[getter]
            fn n_states(&self) -> usize {
                self.inner.n_states()
            }

            /// Number of actions.
            #[getter]
            fn n_actions(&self) -> usize {
                self.inner.n_actions()
            }

            /// Step size alpha.
            #[getter]
            fn alpha(&self) -> f64 {
                self.inner.alpha()
            }

            /// Discount factor gamma.
            #[getter]
            fn gamma(&self) -> f64 {
                self.inner.gamma()
            }

            $($extra)*
        }
    };
}

/// A table of `n_states × n_actions` (both counts checked) and `q0` (if given) of that shape.
fn shape_and_q0(
    n_states: Int,
    n_actions: Int,
    q0: Option<&Bound<'_, PyAny>>,
) -> PyResult<(usize, usize, Option<Vec<f64>>)> {
    let (n_s, n_a) = (
        count("n_states", &n_states)?,
        count("n_actions", &n_actions)?,
    );
    let q0 = q0.map(|q0| f64_table("q0", q0, n_s, n_a)).transpose()?;
    Ok((n_s, n_a, q0))
}

/// Tabular Q-learning (Watkins): ``Q(s,a) += alpha * (r + gamma * max_b Q(s',b) - Q(s,a))``,
/// without bootstrapping when ``terminal`` is true (``s'`` then ends the episode).
///
/// ``q0`` is an optional initial table of shape (n_states, n_actions); Q starts at 0 otherwise.
/// Raises InvalidParameterError for alpha or gamma outside [0, 1] or not finite,
/// ShapeMismatchError for a q0 of the wrong shape.
#[pyclass(module = "ibsr._core", name = "QLearning")]
pub struct PyQLearning {
    inner: QLearning,
}

learner_methods!(
    PyQLearning,
    "One update from the transition (state, action, reward, next_state); ``next_action`` is \
     accepted for a common signature with TrueOnlineSarsa and ignored (off-policy).",
    "Ends an episode (Q-learning keeps no per-episode state; present for symmetry).",
    {
        #[new]
        #[pyo3(
            signature = (n_states, n_actions, *, alpha = Float::of(0.1), gamma = Float::of(0.9), q0 = None),
            text_signature = "(n_states, n_actions, *, alpha=0.1, gamma=0.9, q0=None)"
        )]
        fn new(
            n_states: Int,
            n_actions: Int,
            alpha: Float,
            gamma: Float,
            q0: Option<&Bound<'_, PyAny>>,
        ) -> PyResult<Self> {
            let (alpha, gamma) = (alpha.get("alpha")?, gamma.get("gamma")?);
            let (n_s, n_a, q0) = shape_and_q0(n_states, n_actions, q0)?;
            let mut inner = QLearning::new(n_s, n_a, alpha, gamma).py()?;
            if let Some(q0) = q0 {
                inner = inner.with_q0(q0).py()?;
            }
            Ok(Self { inner })
        }

        fn __repr__(&self) -> String {
            format!(
                "QLearning(n_states={}, n_actions={}, alpha={}, gamma={})",
                self.inner.n_states(),
                self.inner.n_actions(),
                self.inner.alpha(),
                self.inner.gamma()
            )
        }
    }
);

/// True online Sarsa(lambda) (van Seijen et al. 2016), tabular, with exact dutch traces.
///
/// Per step, with Q_t(s,a), Q_t(s',a') read before the update and
/// ``delta = r + gamma * Q_t(s',a') - Q_t(s,a)`` (``Q_t(s',a') = 0`` when terminal): every
/// trace decays by gamma*lambda except ``e(s,a) <- (1-alpha)*gamma*lambda*e(s,a) + 1``; every
/// entry moves by ``alpha * (delta + Q_t(s,a) - Q_old) * e``; then
/// ``Q(s,a) -= alpha * (Q_t(s,a) - Q_old)``; ``Q_old <- Q_t(s',a')``. ``end_episode()`` clears
/// the traces and Q_old. With lam = 0 this is one-step Sarsa.
///
/// ``trace_mode`` is ``"exact"`` (the default) or ``"truncated"``: the reference framework's
/// shortcut that keeps traces only for the ``max_states`` most recently visited states and
/// zeroes traces at or below ``min_trace`` (no longer true online Sarsa; offered to compare).
#[pyclass(module = "ibsr._core", name = "TrueOnlineSarsa")]
pub struct PyTrueOnlineSarsa {
    inner: TrueOnlineSarsa,
}

learner_methods!(
    PyTrueOnlineSarsa,
    "One update from the transition (state, action, reward, next_state, next_action); \
     ``terminal`` means next_state ends the episode (its value is taken as 0).",
    "Ends an episode: clears every eligibility trace and Q_old.",
    {
        #[new]
        #[pyo3(signature = (
            n_states, n_actions, *, alpha = Float::of(0.1), gamma = Float::of(0.9),
            lam = Float::of(0.9), q0 = None, trace_mode = Text::of("exact"),
            max_states = Int::Value(21), min_trace = Float::of(0.01)
        ),
        text_signature = "(n_states, n_actions, *, alpha=0.1, gamma=0.9, lam=0.9, q0=None, trace_mode='exact', max_states=21, min_trace=0.01)"
        )]
        #[allow(clippy::too_many_arguments)]
        fn new(
            n_states: Int,
            n_actions: Int,
            alpha: Float,
            gamma: Float,
            lam: Float,
            q0: Option<&Bound<'_, PyAny>>,
            trace_mode: Text,
            max_states: Int,
            min_trace: Float,
        ) -> PyResult<Self> {
            let (alpha, gamma, lam) = (alpha.get("alpha")?, gamma.get("gamma")?, lam.get("lam")?);
            let (trace_mode, min_trace) =
                (trace_mode.get("trace_mode")?, min_trace.get("min_trace")?);
            let (n_s, n_a, q0) = shape_and_q0(n_states, n_actions, q0)?;
            let mode = match trace_mode.as_str() {
                "exact" => TraceMode::Exact,
                "truncated" => TraceMode::Truncated {
                    max_states: count("max_states", &max_states)?,
                    min_trace,
                },
                other => {
                    return Err(new_err(
                        Kind::InvalidParameter,
                        format!(
                            "invalid parameter `trace_mode` = {other:?}: must be \"exact\" or \
                             \"truncated\""
                        ),
                    ));
                }
            };
            let mut inner = TrueOnlineSarsa::new(n_s, n_a, alpha, gamma, lam)
                .py()?
                .with_trace_mode(mode)
                .py()?;
            if let Some(q0) = q0 {
                inner = inner.with_q0(q0).py()?;
            }
            Ok(Self { inner })
        }

        /// The eligibility trace e(state, action).
        fn trace(&self, state: Int, action: Int) -> PyResult<f64> {
            let s = state_index(&state, self.inner.n_states())?;
            let a = action_index(&action, self.inner.n_actions())?;
            Ok(self.inner.trace(s, a))
        }

        /// Number of non-zero eligibility traces.
        #[getter]
        fn n_active_traces(&self) -> usize {
            self.inner.n_active_traces()
        }

        /// Trace decay lambda.
        #[getter]
        fn lam(&self) -> f64 {
            self.inner.lambda()
        }

        /// ``"exact"`` or ``"truncated"``.
        #[getter]
        fn trace_mode(&self) -> &'static str {
            match self.inner.trace_mode() {
                TraceMode::Exact => "exact",
                _ => "truncated",
            }
        }

        fn __repr__(&self) -> String {
            format!(
                "TrueOnlineSarsa(n_states={}, n_actions={}, alpha={}, gamma={}, lam={}, \
                 trace_mode={:?})",
                self.inner.n_states(),
                self.inner.n_actions(),
                self.inner.alpha(),
                self.inner.gamma(),
                self.inner.lambda(),
                self.trace_mode()
            )
        }
    }
);
