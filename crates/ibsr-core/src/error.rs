//! The one error type of `ibsr-core`.

/// Everything that can go wrong in `ibsr-core`: always a value, never a panic.
///
/// Each variant names the offending parameter or index so that a message read far from the
/// call site (in Python, say) still says what was wrong.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// A numeric parameter is outside its allowed range, or not finite.
    #[error("invalid parameter `{name}` = {value}: {expected}")]
    InvalidParameter {
        /// Name of the parameter, as the user spells it (`alpha`, `temperature`, ...).
        name: &'static str,
        /// The rejected value, formatted.
        value: String,
        /// What would have been accepted, e.g. `must lie in [0, 1]`.
        expected: &'static str,
    },
    /// A state index is not below the number of states.
    #[error("state {state} out of range: the state space has {n_states} states")]
    StateOutOfRange {
        /// The rejected index.
        state: usize,
        /// Number of states of the space.
        n_states: usize,
    },
    /// An action index is not below the number of actions.
    #[error("action {action} out of range: there are {n_actions} actions")]
    ActionOutOfRange {
        /// The rejected index.
        action: usize,
        /// Number of actions.
        n_actions: usize,
    },
    /// A feature tuple does not fit the state space (wrong length or a value too large).
    #[error("invalid features {features:?} for state space with sizes {sizes:?}: {reason}")]
    InvalidFeatures {
        /// The rejected tuple.
        features: Vec<usize>,
        /// Sizes of the state space.
        sizes: Vec<usize>,
        /// Why it was rejected.
        reason: String,
    },
    /// A state space or table whose size is zero, overflows, or would not fit in memory.
    #[error("state space too large or empty: {0}")]
    InvalidSize(String),
    /// Two things that must agree in length or shape do not.
    #[error("shape mismatch for `{name}`: expected {expected}, got {actual}")]
    ShapeMismatch {
        /// What was being checked.
        name: &'static str,
        /// The expected length or shape.
        expected: String,
        /// The length or shape received.
        actual: String,
    },
    /// An environment could not be stepped or reset: the environment's own error, kept as
    /// the source so that callers can downcast it (`err.source()`, or the field itself).
    #[error("environment error: {0}")]
    Env(#[source] Box<dyn std::error::Error + Send + Sync>),
    /// A file could not be read or written (the path and the operating system's reason).
    #[error("I/O error on `{path}`: {reason}")]
    Io {
        /// The file concerned.
        path: String,
        /// What the operating system said.
        reason: String,
    },
    /// A saved agent is truncated, corrupt, of another format version, or inconsistent.
    #[error("invalid saved agent: {what}")]
    InvalidFile {
        /// What exactly was wrong (which field, which check).
        what: String,
    },
    /// A configuration (JSON) could not be parsed.
    #[error("invalid configuration: {0}")]
    InvalidConfig(String),
    /// The caller's cancel flag was set while runs were in progress (Ctrl-C): the run
    /// stopped between two steps, and its partial record was dropped.
    #[error("cancelled: the runs were stopped before they finished")]
    Cancelled,
}

/// `Result` with [`Error`] as its error type.
pub type Result<T, E = Error> = std::result::Result<T, E>;

impl Error {
    /// Builds [`Error::Env`] from an environment's error.
    pub fn env(source: impl Into<Box<dyn std::error::Error + Send + Sync>>) -> Self {
        Error::Env(source.into())
    }

    /// Builds [`Error::InvalidParameter`] from any displayable value.
    pub fn invalid(
        name: &'static str,
        value: impl std::fmt::Display,
        expected: &'static str,
    ) -> Self {
        Error::InvalidParameter {
            name,
            value: value.to_string(),
            expected,
        }
    }
}

/// Checks that `value` is finite and lies in `[0, 1]`.
pub fn check_unit_interval(name: &'static str, value: f64) -> Result<f64> {
    if value.is_finite() && (0.0..=1.0).contains(&value) {
        Ok(value)
    } else {
        Err(Error::invalid(
            name,
            value,
            "must be a finite number in [0, 1]",
        ))
    }
}

/// Checks that `value` is finite and not negative.
pub fn check_non_negative(name: &'static str, value: f64) -> Result<f64> {
    if value.is_finite() && value >= 0.0 {
        Ok(value)
    } else {
        Err(Error::invalid(name, value, "must be a finite number >= 0"))
    }
}
