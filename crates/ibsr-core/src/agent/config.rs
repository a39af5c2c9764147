//! The configuration of an agent: its learner's parameters and a typed [`Selector`], the
//! three presets of the paper's comparison, and the flat JSON form (the "wire" form) that
//! other languages and saved agents use.

use std::num::NonZeroUsize;

use serde::{Deserialize, Serialize};
use serde_json::Value;

use crate::error::{Error, Result, check_non_negative, check_unit_interval};
use crate::learner::TraceMode;
use crate::select::{
    Annealing, DEFAULT_NAIVE_MAX_SIZE, HeuristicSign, Selection, check_temperature,
};

/// Which value learner an agent uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum LearnerKind {
    /// Tabular Q-learning ([`crate::QLearning`]).
    QLearning,
    /// Tabular true online Sarsa(λ) ([`crate::TrueOnlineSarsa`]).
    TrueOnlineSarsa,
}

/// Which action selector an agent uses: the name of a [`Selector`] variant (the `selector`
/// key of the JSON form).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SelectorKind {
    /// Boltzmann over the raw Q values of the state (SR, "softmax regression").
    Boltzmann,
    /// Boltzmann over `Q + bias` ([`crate::select::q_bias()`]; QBIASSR).
    QBiased,
    /// Informed-biased: Boltzmann or argmax over `Q + bias ∓ w · I`, annealed (iBSR).
    Informed,
}

/// Low-reward-loop evasion on a fixed-temperature selector ([`crate::select::Lrle`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct LrleConfig {
    /// The window `L`; `None`: `⌊ln 0.01 / ln γλ⌋` clipped to `[4, n_states/4]`
    /// ([`crate::select::Lrle::window_for`]).
    pub window: Option<NonZeroUsize>,
}

/// How an agent chooses its actions, with the parameters of that selector and no others.
#[derive(Debug, Clone, PartialEq)]
pub enum Selector {
    /// Boltzmann over the raw Q values of the state (SR).
    Boltzmann {
        /// The temperature (`T0` of LRLE), finite and ≥ 0.
        temperature: f64,
        /// Low-reward-loop evasion, if on.
        lrle: Option<LrleConfig>,
    },
    /// Boltzmann over `Q + bias` (QBIASSR).
    QBiased {
        /// The temperature (`T0` of LRLE), finite and ≥ 0.
        temperature: f64,
        /// Low-reward-loop evasion, if on.
        lrle: Option<LrleConfig>,
        /// Inputs with at most this many values are summed from the table at each step,
        /// larger ones through incrementally kept marginal sums ([`crate::select::QBias`]).
        bias_naive_max_size: usize,
    },
    /// Boltzmann (or its argmax) over `Q + bias ∓ w · I` with an annealed temperature (iBSR).
    Informed(InformedConfig),
}

/// The parameters of the informed-biased selector ([`Selector::Informed`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct InformedConfig {
    /// The heuristic weight `w ≥ 0`.
    pub heuristic_weight: f64,
    /// How `I` enters the scores.
    pub heuristic_sign: HeuristicSign,
    /// Sample from the softmax or take its argmax.
    pub selection: Selection,
    /// The temperature schedule of each episode (`T_max`, `T_min`, `ε`).
    pub annealing: Annealing,
    /// Whether the scores include the Q-bias (`false`: `Q ∓ w · I`, the
    /// `tosl-ibsr-noqbias` ablation).
    pub q_bias: bool,
    /// As for [`Selector::QBiased`].
    pub bias_naive_max_size: usize,
}

impl Selector {
    /// The variant's name.
    pub fn kind(&self) -> SelectorKind {
        match self {
            Selector::Boltzmann { .. } => SelectorKind::Boltzmann,
            Selector::QBiased { .. } => SelectorKind::QBiased,
            Selector::Informed { .. } => SelectorKind::Informed,
        }
    }
}

/// Everything that defines an agent. Serialises to and from the flat JSON object of
/// [`AgentConfig::to_json`] (unknown fields rejected, every value validated in the
/// conversion), so other languages can pass configurations and overrides.
///
/// Defaults of the informed selector (the paper gives none; docs/design.md §6.1 says `w` matters):
/// - `heuristic_weight = 5` (per metre). Q is on the reward scale (R = 10, collisions −R); with
///   grid cells of 0.5 m one cell nearer the goal is worth 2.5, a quarter of R: enough to make
///   the untrained agent head for the goal, small enough that a few learned collision penalties
///   (each −R · α = −1 at first, growing with repetition) override it. `w = 1` barely moves the
///   choice; `w ≥ 20` makes the agent a greedy planner that learning hardly corrects.
/// - `t_max = 1`, `t_min = 0.05`, `epsilon = 0.001`: the temperature falls to ≈ 0.03 · T_max
///   after 3600 steps (one paper episode), so exploration is broad early and nearly greedy
///   late, and it never reaches 0 (pure greedy would freeze the "stay" trap).
/// - `heuristic_sign = subtract`, `selection = sample` (see [`HeuristicSign`], [`Selection`]).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "WireConfig", into = "WireConfig")]
pub struct AgentConfig {
    /// A label for reports (`"q-sr"`, `"tosl-qbiassr"`, `"tosl-ibsr"` for the presets).
    pub name: String,
    /// The value learner.
    pub learner: LearnerKind,
    /// Step size α ∈ [0, 1].
    pub alpha: f64,
    /// Discount γ ∈ [0, 1].
    pub gamma: f64,
    /// Trace decay λ ∈ [0, 1] (true online Sarsa only).
    pub lambda: f64,
    /// How true online Sarsa keeps its traces.
    pub trace_mode: TraceMode,
    /// Initial value of every Q entry (finite).
    pub initial_q: f64,
    /// The action selector and its parameters.
    pub selector: Selector,
}

/// The flat JSON form of [`AgentConfig`]: every selector's parameters side by side (the
/// format of `to_json`, of `Agent.config` in Python and of saved agents). Parameters of the
/// selectors not chosen are checked too and, in the typed form, dropped; converting back
/// fills them with the defaults.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct WireConfig {
    name: String,
    learner: LearnerKind,
    selector: SelectorKind,
    alpha: f64,
    gamma: f64,
    lambda: f64,
    trace_mode: TraceMode,
    initial_q: f64,
    temperature: f64,
    lrle: bool,
    lrle_window: Option<usize>,
    heuristic_weight: f64,
    heuristic_sign: HeuristicSign,
    selection: Selection,
    t_max: f64,
    t_min: f64,
    epsilon: f64,
    /// Written only when off, so that configurations and saved agents from before the option
    /// existed (the bias always on) read and write back byte for byte.
    #[serde(default = "default_q_bias", skip_serializing_if = "is_on")]
    q_bias: bool,
    bias_naive_max_size: usize,
}

fn default_q_bias() -> bool {
    true
}

fn is_on(flag: &bool) -> bool {
    *flag
}

/// The defaults of every selector parameter (what a preset has for the selectors it does
/// not use).
const DEFAULT_TEMPERATURE: f64 = 1.0;
const DEFAULT_HEURISTIC_WEIGHT: f64 = 5.0;
const DEFAULT_T_MAX: f64 = 1.0;
const DEFAULT_T_MIN: f64 = 0.05;
const DEFAULT_EPSILON: f64 = 0.001;

impl TryFrom<WireConfig> for AgentConfig {
    type Error = Error;

    /// Checks every parameter (the error names the first bad one) and keeps the chosen
    /// selector's.
    fn try_from(w: WireConfig) -> Result<Self> {
        check_unit_interval("alpha", w.alpha)?;
        check_unit_interval("gamma", w.gamma)?;
        check_unit_interval("lambda", w.lambda)?;
        w.trace_mode.validate()?;
        if !w.initial_q.is_finite() {
            return Err(Error::invalid("initial_q", w.initial_q, "must be finite"));
        }
        check_temperature(w.temperature)?;
        if w.lrle && w.selector == SelectorKind::Informed {
            return Err(Error::invalid(
                "lrle",
                true,
                "applies to the boltzmann and q_biased selectors only",
            ));
        }
        let window = match w.lrle_window {
            None => None,
            Some(n) => Some(
                NonZeroUsize::new(n)
                    .ok_or_else(|| Error::invalid("lrle_window", 0, "must be at least 1"))?,
            ),
        };
        check_non_negative("heuristic_weight", w.heuristic_weight)?;
        if !w.q_bias && w.selector != SelectorKind::Informed {
            return Err(Error::invalid(
                "q_bias",
                false,
                "applies to the informed selector only (boltzmann never has the bias, \
                 q_biased always has it)",
            ));
        }
        let annealing = Annealing::new(w.t_max, w.t_min, w.epsilon)?;
        let lrle = w.lrle.then_some(LrleConfig { window });
        let selector = match w.selector {
            SelectorKind::Boltzmann => Selector::Boltzmann {
                temperature: w.temperature,
                lrle,
            },
            SelectorKind::QBiased => Selector::QBiased {
                temperature: w.temperature,
                lrle,
                bias_naive_max_size: w.bias_naive_max_size,
            },
            SelectorKind::Informed => Selector::Informed(InformedConfig {
                heuristic_weight: w.heuristic_weight,
                heuristic_sign: w.heuristic_sign,
                selection: w.selection,
                annealing,
                q_bias: w.q_bias,
                bias_naive_max_size: w.bias_naive_max_size,
            }),
        };
        Ok(AgentConfig {
            name: w.name,
            learner: w.learner,
            alpha: w.alpha,
            gamma: w.gamma,
            lambda: w.lambda,
            trace_mode: w.trace_mode,
            initial_q: w.initial_q,
            selector,
        })
    }
}

impl From<AgentConfig> for WireConfig {
    fn from(c: AgentConfig) -> Self {
        WireConfig::from(&c)
    }
}

impl From<&AgentConfig> for WireConfig {
    fn from(c: &AgentConfig) -> Self {
        let mut w = WireConfig {
            name: c.name.clone(),
            learner: c.learner,
            selector: c.selector.kind(),
            alpha: c.alpha,
            gamma: c.gamma,
            lambda: c.lambda,
            trace_mode: c.trace_mode,
            initial_q: c.initial_q,
            temperature: DEFAULT_TEMPERATURE,
            lrle: false,
            lrle_window: None,
            heuristic_weight: DEFAULT_HEURISTIC_WEIGHT,
            heuristic_sign: HeuristicSign::default(),
            selection: Selection::default(),
            t_max: DEFAULT_T_MAX,
            t_min: DEFAULT_T_MIN,
            epsilon: DEFAULT_EPSILON,
            q_bias: true,
            bias_naive_max_size: DEFAULT_NAIVE_MAX_SIZE,
        };
        let mut set_lrle = |lrle: &Option<LrleConfig>| {
            w.lrle = lrle.is_some();
            w.lrle_window = lrle.and_then(|l| l.window).map(NonZeroUsize::get);
        };
        match &c.selector {
            Selector::Boltzmann { temperature, lrle } => {
                set_lrle(lrle);
                w.temperature = *temperature;
            }
            Selector::QBiased {
                temperature,
                lrle,
                bias_naive_max_size,
            } => {
                set_lrle(lrle);
                w.temperature = *temperature;
                w.bias_naive_max_size = *bias_naive_max_size;
            }
            Selector::Informed(i) => {
                w.heuristic_weight = i.heuristic_weight;
                w.heuristic_sign = i.heuristic_sign;
                w.selection = i.selection;
                let a = &i.annealing;
                (w.t_max, w.t_min, w.epsilon) = (a.t_max(), a.t_min(), a.epsilon());
                w.q_bias = i.q_bias;
                w.bias_naive_max_size = i.bias_naive_max_size;
            }
        }
        w
    }
}

/// Where a configuration to resolve starts from ([`AgentConfig::resolve`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ConfigBase<'a> {
    /// A preset's name (see [`AgentConfig::by_name`]).
    Preset(&'a str),
    /// A complete configuration in the JSON form (every field present).
    Complete(&'a Value),
}

/// Parses the JSON form, turning the parser's complaint into [`Error::InvalidConfig`].
fn wire_from_value(value: Value) -> Result<WireConfig> {
    serde_json::from_value(value).map_err(|e| Error::InvalidConfig(e.to_string()))
}

/// TOSL-iBSR's informed selector with the defaults of [`AgentConfig`].
fn default_informed() -> InformedConfig {
    InformedConfig {
        heuristic_weight: DEFAULT_HEURISTIC_WEIGHT,
        heuristic_sign: HeuristicSign::Subtract,
        selection: Selection::Sample,
        annealing: Annealing::new(DEFAULT_T_MAX, DEFAULT_T_MIN, DEFAULT_EPSILON)
            .expect("the default annealing is valid"),
        q_bias: true,
        bias_naive_max_size: DEFAULT_NAIVE_MAX_SIZE,
    }
}

impl AgentConfig {
    fn base(name: &str, learner: LearnerKind, selector: Selector) -> Self {
        AgentConfig {
            name: name.to_string(),
            learner,
            alpha: 0.1,
            gamma: 0.9,
            lambda: 0.9,
            trace_mode: TraceMode::Exact,
            initial_q: 0.0,
            selector,
        }
    }

    /// Q-SR: Q-learning with Boltzmann selection on the raw Q values at the reference
    /// framework's fixed `T = 1`; α = 0.1, γ = 0.9.
    pub fn q_sr() -> Self {
        let selector = Selector::Boltzmann {
            temperature: DEFAULT_TEMPERATURE,
            lrle: None,
        };
        Self::base("q-sr", LearnerKind::QLearning, selector)
    }

    /// TOSL-QBIASSR: true online Sarsa(λ) with Q-biased Boltzmann selection (T0 = 1) and
    /// low-reward-loop evasion; α = 0.1, γ = 0.9, λ = 0.9, exact traces.
    pub fn tosl_qbiassr() -> Self {
        let selector = Selector::QBiased {
            temperature: DEFAULT_TEMPERATURE,
            lrle: Some(LrleConfig { window: None }),
            bias_naive_max_size: DEFAULT_NAIVE_MAX_SIZE,
        };
        Self::base("tosl-qbiassr", LearnerKind::TrueOnlineSarsa, selector)
    }

    /// TOSL-iBSR: true online Sarsa(λ) with informed-biased softmax selection and annealing;
    /// α = 0.1, γ = 0.9, λ = 0.9, exact traces, the informed defaults of [`AgentConfig`].
    pub fn tosl_ibsr() -> Self {
        Self::base(
            "tosl-ibsr",
            LearnerKind::TrueOnlineSarsa,
            Selector::Informed(default_informed()),
        )
    }

    /// TOSL-iBSR with `informed` changed by `edit` and the name `name`: the readings and
    /// controls of docs/design.md §12 that differ from the default in the selector only.
    fn tosl_ibsr_with(name: &str, edit: impl FnOnce(&mut InformedConfig)) -> Self {
        let mut informed = default_informed();
        edit(&mut informed);
        Self::base(
            name,
            LearnerKind::TrueOnlineSarsa,
            Selector::Informed(informed),
        )
    }

    /// The preset called `name` (case and `_`/`-` insensitive; `qsr` for `q-sr`): one of
    /// [`AgentConfig::NAMES`].
    ///
    /// - `q-sr`, `tosl-qbiassr`, `tosl-ibsr`: the paper's comparison.
    /// - `tosl-ibsr-paper`: the selector as printed: `Q_biased + I`, weight 1, argmax.
    /// - `tosl-ibsr-signfix`: the same with the sign corrected: `Q_biased − I`, weight 1,
    ///   argmax.
    /// - `tosl-ibsr-alpha0`, `tosl-ibsr-alpha0-argmax`: TOSL-iBSR with α = 0 (nothing is
    ///   learned: the heuristic, the untrained bias and the annealing alone), sampled and argmax.
    /// - `q-ibsr`: Q-learning with TOSL-iBSR's informed selector.
    /// - `tosl-sr`: true online Sarsa(λ) with plain Boltzmann at `T = 1` (no bias, no LRLE).
    /// - `tosl-ibsr-noqbias`: TOSL-iBSR's scores without the Q-bias, `Q − w · I`.
    /// - `tosl-ibsr-noanneal`: TOSL-iBSR at the fixed temperature `T = T_max = 1`.
    ///
    /// ```
    /// use ibsr_core::{AgentConfig, LearnerKind, agent::Selector};
    /// let c = AgentConfig::by_name("q-ibsr")?;
    /// assert_eq!(c.learner, LearnerKind::QLearning);
    /// assert!(matches!(c.selector, Selector::Informed(_)));
    /// assert_eq!(AgentConfig::by_name("TOSL_IBSR_ALPHA0")?.alpha, 0.0);
    /// # Ok::<(), ibsr_core::Error>(())
    /// ```
    pub fn by_name(name: &str) -> Result<Self> {
        let key = name.to_ascii_lowercase().replace('_', "-");
        let config = match key.as_str() {
            "q-sr" | "qsr" => Self::q_sr(),
            "tosl-qbiassr" => Self::tosl_qbiassr(),
            "tosl-ibsr" => Self::tosl_ibsr(),
            "tosl-ibsr-paper" => Self::tosl_ibsr_with("tosl-ibsr-paper", |c| {
                c.heuristic_sign = HeuristicSign::PaperLiteral;
                c.heuristic_weight = 1.0;
                c.selection = Selection::Argmax;
            }),
            "tosl-ibsr-signfix" => Self::tosl_ibsr_with("tosl-ibsr-signfix", |c| {
                c.heuristic_weight = 1.0;
                c.selection = Selection::Argmax;
            }),
            "tosl-ibsr-alpha0" => AgentConfig {
                alpha: 0.0,
                ..Self::tosl_ibsr_with("tosl-ibsr-alpha0", |_| {})
            },
            "tosl-ibsr-alpha0-argmax" => AgentConfig {
                alpha: 0.0,
                ..Self::tosl_ibsr_with("tosl-ibsr-alpha0-argmax", |c| {
                    c.selection = Selection::Argmax;
                })
            },
            "q-ibsr" => Self::base(
                "q-ibsr",
                LearnerKind::QLearning,
                Selector::Informed(default_informed()),
            ),
            "tosl-sr" => Self::base(
                "tosl-sr",
                LearnerKind::TrueOnlineSarsa,
                Selector::Boltzmann {
                    temperature: DEFAULT_TEMPERATURE,
                    lrle: None,
                },
            ),
            "tosl-ibsr-noqbias" => Self::tosl_ibsr_with("tosl-ibsr-noqbias", |c| c.q_bias = false),
            "tosl-ibsr-noanneal" => Self::tosl_ibsr_with("tosl-ibsr-noanneal", |c| {
                c.annealing = Annealing::new(DEFAULT_T_MAX, DEFAULT_T_MAX, 0.0)
                    .expect("a constant temperature is a valid annealing");
            }),
            _ => {
                return Err(Error::InvalidConfig(format!(
                    "unknown agent `{name}`: expected one of {:?}",
                    Self::NAMES
                )));
            }
        };
        Ok(config)
    }

    /// The names [`AgentConfig::by_name`] accepts: the paper's three learners, then the
    /// selector readings and the controls of docs/design.md §12.
    pub const NAMES: [&'static str; 11] = [
        "q-sr",
        "tosl-qbiassr",
        "tosl-ibsr",
        "tosl-ibsr-paper",
        "tosl-ibsr-signfix",
        "tosl-ibsr-alpha0",
        "tosl-ibsr-alpha0-argmax",
        "q-ibsr",
        "tosl-sr",
        "tosl-ibsr-noqbias",
        "tosl-ibsr-noanneal",
    ];

    /// Checks every parameter; the error names the first bad one. (A configuration that
    /// came from JSON has been checked already; this is for one built or edited in Rust.)
    pub fn validate(&self) -> Result<()> {
        AgentConfig::try_from(WireConfig::from(self)).map(|_| ())
    }

    /// Resolves a configuration as the bindings receive it: a preset or a complete
    /// configuration, then `overrides` (a JSON object of fields to replace, or `None`),
    /// validated. Unknown presets and fields, wrongly typed values and a non-object are
    /// [`Error::InvalidConfig`]; bad values [`Error::InvalidParameter`].
    ///
    /// ```
    /// use ibsr_core::agent::{AgentConfig, ConfigBase};
    /// let overrides = serde_json::json!({"heuristic_weight": 2.0});
    /// let c = AgentConfig::resolve(ConfigBase::Preset("tosl-ibsr"), Some(&overrides))?;
    /// assert_eq!(c.to_value()["heuristic_weight"], 2.0);
    /// let again = AgentConfig::resolve(ConfigBase::Complete(&c.to_value()), None)?;
    /// assert_eq!(again, c);
    /// # Ok::<(), ibsr_core::Error>(())
    /// ```
    pub fn resolve(base: ConfigBase<'_>, overrides: Option<&Value>) -> Result<Self> {
        let base = match base {
            ConfigBase::Preset(name) => Self::by_name(name)?,
            ConfigBase::Complete(value) => Self::from_value(value.clone())?,
        };
        match overrides {
            Some(o) => base.with_overrides(o),
            None => Ok(base),
        }
    }

    /// This configuration with the fields of a JSON object replaced, validated. Unknown
    /// fields and wrongly typed values are [`Error::InvalidConfig`].
    pub fn with_overrides(&self, overrides: &Value) -> Result<Self> {
        let Value::Object(overrides) = overrides else {
            return Err(Error::InvalidConfig(
                "overrides must be a JSON object".into(),
            ));
        };
        let mut value = self.to_value();
        let map = value.as_object_mut().expect("the JSON form is an object");
        for (k, v) in overrides {
            map.insert(k.clone(), v.clone());
        }
        Self::from_value(value)
    }

    /// [`AgentConfig::with_overrides`] from JSON text.
    ///
    /// ```
    /// use ibsr_core::AgentConfig;
    /// let c = AgentConfig::tosl_ibsr().with_overrides_json(r#"{"alpha": 0.2}"#)?;
    /// assert_eq!(c.alpha, 0.2);
    /// assert!(AgentConfig::q_sr().with_overrides_json(r#"{"alpah": 0.2}"#).is_err());
    /// # Ok::<(), ibsr_core::Error>(())
    /// ```
    pub fn with_overrides_json(&self, json: &str) -> Result<Self> {
        let overrides: Value =
            serde_json::from_str(json).map_err(|e| Error::InvalidConfig(e.to_string()))?;
        self.with_overrides(&overrides)
    }

    /// The configuration in its JSON form (an object with every field).
    pub fn to_value(&self) -> Value {
        serde_json::to_value(WireConfig::from(self)).expect("the JSON form serialises")
    }

    /// A configuration from its JSON form (all fields required, unknown ones rejected),
    /// validated.
    pub fn from_value(value: Value) -> Result<Self> {
        AgentConfig::try_from(wire_from_value(value)?)
    }

    /// The configuration as JSON text.
    pub fn to_json(&self) -> String {
        serde_json::to_string(&WireConfig::from(self)).expect("the JSON form serialises")
    }

    /// A configuration from JSON text (all fields required, unknown ones rejected), validated.
    pub fn from_json(json: &str) -> Result<Self> {
        let wire: WireConfig =
            serde_json::from_str(json).map_err(|e| Error::InvalidConfig(e.to_string()))?;
        AgentConfig::try_from(wire)
    }
}

impl Default for AgentConfig {
    /// TOSL-iBSR, the paper's learner.
    fn default() -> Self {
        Self::tosl_ibsr()
    }
}
