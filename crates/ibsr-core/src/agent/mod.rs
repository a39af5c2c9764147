//! Agents: a learner plus an action selector, configured by [`AgentConfig`]. The three
//! learners of the paper's comparison are [`AgentConfig::q_sr`], [`AgentConfig::tosl_qbiassr`]
//! and [`AgentConfig::tosl_ibsr`].

pub mod config;

pub use config::{
    AgentConfig, ConfigBase, InformedConfig, LearnerKind, LrleConfig, Selector, SelectorKind,
};

use crate::error::Result;
use crate::learner::{Learner, QLearning, Step, TrueOnlineSarsa};
use crate::rng::Rng;
use crate::select::{Lrle, QBias, Selection, add_heuristic, argmax_random_ties, sample_boltzmann};
use crate::space::StateSpace;

/// The temperature of a fixed-temperature selector: constant, or raised by LRLE.
#[derive(Debug, Clone, PartialEq)]
pub(crate) enum Temperature {
    Fixed(f64),
    Lrle(Lrle),
}

impl Temperature {
    fn new(t0: f64, lrle: &Option<LrleConfig>, window_for: impl FnOnce() -> usize) -> Result<Self> {
        Ok(match lrle {
            None => Temperature::Fixed(t0),
            Some(l) => {
                let window = l.window.map_or_else(window_for, |w| w.get());
                Temperature::Lrle(Lrle::new(window, t0)?)
            }
        })
    }

    fn current(&self) -> f64 {
        match self {
            Temperature::Fixed(t) => *t,
            Temperature::Lrle(l) => l.temperature(),
        }
    }

    /// The temperature of a selection in `state` (LRLE may raise it).
    #[inline]
    fn for_state(&mut self, state: usize) -> f64 {
        match self {
            Temperature::Fixed(t) => *t,
            Temperature::Lrle(l) => l.temperature_for(state),
        }
    }
}

/// The selector's run-time state, by selector: what [`Agent::act`] works with.
#[derive(Debug, Clone, PartialEq)]
pub(crate) enum SelectorState {
    Boltzmann(Temperature),
    QBiased(QBias, Temperature),
    /// `params.annealing` is the live schedule; `bias` is `None` when `params.q_bias` is off.
    Informed {
        bias: Option<QBias>,
        params: InformedConfig,
    },
}

impl SelectorState {
    /// The Q-bias, for the selectors that have one.
    pub(crate) fn bias(&self) -> Option<&QBias> {
        match self {
            SelectorState::Boltzmann(_) => None,
            SelectorState::QBiased(bias, _) => Some(bias),
            SelectorState::Informed { bias, .. } => bias.as_ref(),
        }
    }

    pub(crate) fn bias_mut(&mut self) -> Option<&mut QBias> {
        match self {
            SelectorState::Boltzmann(_) => None,
            SelectorState::QBiased(bias, _) => Some(bias),
            SelectorState::Informed { bias, .. } => bias.as_mut(),
        }
    }

    /// The fixed-temperature selectors' temperature.
    pub(crate) fn fixed_temperature_mut(&mut self) -> Option<&mut Temperature> {
        match self {
            SelectorState::Boltzmann(t) | SelectorState::QBiased(_, t) => Some(t),
            SelectorState::Informed { .. } => None,
        }
    }
}

/// A learning agent: a learner, an action selector and its own seeded RNG.
///
/// The cycle per step is [`Agent::act`] in `s`, the environment step, [`Agent::act`] in `s'`
/// (for on-policy learners, before the update), then [`Agent::learn`]; [`Agent::begin_episode`]
/// at every episode start resets traces, temperature and the LRLE window (Q is kept).
/// [`crate::train::train`] runs exactly this cycle.
#[derive(Debug, Clone)]
pub struct Agent {
    pub(crate) config: AgentConfig,
    pub(crate) space: StateSpace,
    pub(crate) n_actions: usize,
    pub(crate) learner: Learner,
    pub(crate) selector: SelectorState,
    pub(crate) rng: Rng,
    /// Scores of the current state.
    z: Vec<f64>,
    /// Bias, then Boltzmann weights.
    scratch: Vec<f64>,
}

/// Two agents are equal when everything that decides their future behaviour is (scratch
/// buffers excluded).
impl PartialEq for Agent {
    fn eq(&self, other: &Self) -> bool {
        self.config == other.config
            && self.space == other.space
            && self.n_actions == other.n_actions
            && self.learner == other.learner
            && self.selector == other.selector
            && self.rng == other.rng
    }
}

impl Agent {
    /// An agent for `space` and `n_actions` actions, validated, with its RNG seeded by `seed`.
    pub fn new(
        config: &AgentConfig,
        space: &StateSpace,
        n_actions: usize,
        seed: u64,
    ) -> Result<Self> {
        config.validate()?;
        let n_states = space.n_states();
        let mut learner = match config.learner {
            config::LearnerKind::QLearning => Learner::QLearning(QLearning::new(
                n_states,
                n_actions,
                config.alpha,
                config.gamma,
            )?),
            config::LearnerKind::TrueOnlineSarsa => Learner::TrueOnlineSarsa(
                TrueOnlineSarsa::new(
                    n_states,
                    n_actions,
                    config.alpha,
                    config.gamma,
                    config.lambda,
                )?
                .with_trace_mode(config.trace_mode)?,
            ),
        };
        if config.initial_q != 0.0 {
            learner.set_q(vec![config.initial_q; n_states * n_actions])?;
        }
        let bias = |naive_max_size: usize| {
            QBias::with_naive_max_size(space, n_actions, learner.q(), naive_max_size)
        };
        let window_for = || Lrle::window_for(config.gamma, config.lambda, n_states);
        let selector = match &config.selector {
            Selector::Boltzmann { temperature, lrle } => {
                SelectorState::Boltzmann(Temperature::new(*temperature, lrle, window_for)?)
            }
            Selector::QBiased {
                temperature,
                lrle,
                bias_naive_max_size,
            } => SelectorState::QBiased(
                bias(*bias_naive_max_size)?,
                Temperature::new(*temperature, lrle, window_for)?,
            ),
            Selector::Informed(params) => SelectorState::Informed {
                bias: params
                    .q_bias
                    .then(|| bias(params.bias_naive_max_size))
                    .transpose()?,
                params: *params,
            },
        };
        Ok(Agent {
            config: config.clone(),
            space: space.clone(),
            n_actions,
            learner,
            selector,
            rng: Rng::new(seed),
            z: vec![0.0; n_actions],
            scratch: vec![0.0; n_actions],
        })
    }

    /// Starts an episode: traces and `Q_old` reset, temperature back to its start (`T0` or
    /// `T_max`), LRLE window emptied. Q carries over.
    pub fn begin_episode(&mut self) {
        self.learner.end_episode();
        match &mut self.selector {
            SelectorState::Boltzmann(t) | SelectorState::QBiased(_, t) => {
                if let Temperature::Lrle(l) = t {
                    l.reset();
                }
            }
            SelectorState::Informed { params, .. } => params.annealing.reset(),
        }
    }

    /// Cuts the eligibility traces without touching the temperature: used when the task
    /// restarts inside an episode (the trajectory is broken, the episode goes on).
    pub fn end_trajectory(&mut self) {
        self.learner.end_episode();
    }

    /// Chooses an action in `state`. `heuristic` holds `I(s'_a)` for every action (required,
    /// finite, by the informed selector; ignored, and may be empty, otherwise). Draws exactly
    /// one number from the agent's RNG.
    ///
    /// LRLE sees the steps passed to [`Agent::learn`] so far: for on-policy learners, which
    /// choose `a'` before learning the step that led to `s'`, its window ends one step before
    /// the current state.
    pub fn act(&mut self, state: usize, heuristic: &[f64]) -> Result<usize> {
        self.space.check_state(state)?;
        let n = self.n_actions;
        let q = self.learner.q();
        let row = &q[state * n..(state + 1) * n];
        // `z = Q(s) + bias(s)`, into `self.z`.
        let biased = |bias: &QBias, z: &mut [f64], scratch: &mut [f64]| -> Result<()> {
            bias.bias(q, state, scratch)?;
            for ((z, &qv), &b) in z.iter_mut().zip(row).zip(scratch.iter()) {
                *z = qv + b;
            }
            Ok(())
        };
        match &mut self.selector {
            // Plain Boltzmann reads the table row directly.
            SelectorState::Boltzmann(t) => {
                let t = t.for_state(state);
                sample_boltzmann(row, t, &mut self.rng, &mut self.scratch)
            }
            SelectorState::QBiased(bias, t) => {
                biased(bias, &mut self.z, &mut self.scratch)?;
                let t = t.for_state(state);
                sample_boltzmann(&self.z, t, &mut self.rng, &mut self.scratch)
            }
            SelectorState::Informed { bias, params } => {
                match bias {
                    Some(bias) => biased(bias, &mut self.z, &mut self.scratch)?,
                    None => self.z.copy_from_slice(row),
                }
                add_heuristic(
                    &mut self.z,
                    heuristic,
                    params.heuristic_weight,
                    params.heuristic_sign,
                )?;
                let annealing = &mut params.annealing;
                let t = annealing.temperature();
                let action = match params.selection {
                    Selection::Sample => {
                        sample_boltzmann(&self.z, t, &mut self.rng, &mut self.scratch)?
                    }
                    Selection::Argmax => argmax_random_ties(&self.z, &mut self.rng)?,
                };
                annealing.step();
                Ok(action)
            }
        }
    }

    /// Learns from `step`; its `next_action` is the action [`Agent::act`] chose in
    /// `next_state` (ignored by Q-learning).
    pub fn learn(&mut self, step: &Step) -> Result<()> {
        match self.selector.bias_mut() {
            Some(bias) if bias.tracks_changes() => self.learner.update_with_sink(step, bias)?,
            _ => self.learner.update(step)?,
        }
        if let Some(Temperature::Lrle(l)) = self.selector.fixed_temperature_mut() {
            l.record(step.state, step.reward)?;
        }
        Ok(())
    }

    /// The Q table, row-major `n_states × n_actions`.
    pub fn q(&self) -> &[f64] {
        self.learner.q()
    }

    /// The temperature the next selection will start from (LRLE may raise it in `act`).
    pub fn temperature(&self) -> f64 {
        match &self.selector {
            SelectorState::Boltzmann(t) | SelectorState::QBiased(_, t) => t.current(),
            SelectorState::Informed { params, .. } => params.annealing.temperature(),
        }
    }

    /// The configuration.
    pub fn config(&self) -> &AgentConfig {
        &self.config
    }

    /// The state space.
    pub fn state_space(&self) -> &StateSpace {
        &self.space
    }

    /// Number of actions.
    pub fn n_actions(&self) -> usize {
        self.n_actions
    }

    /// The learner.
    pub fn learner(&self) -> &Learner {
        &self.learner
    }

    /// Whether [`Agent::act`] needs the heuristic costs (the informed selector).
    pub fn uses_heuristic(&self) -> bool {
        matches!(self.selector, SelectorState::Informed { .. })
    }

    /// Whether the next action must be chosen before [`Agent::learn`] (true online Sarsa).
    pub fn is_on_policy(&self) -> bool {
        self.learner.is_on_policy()
    }
}
