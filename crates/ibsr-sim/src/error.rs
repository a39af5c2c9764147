//! The error type of `ibsr-sim`.

/// Everything that can go wrong in `ibsr-sim`: bad scene files, bad maps, bad configuration.
///
/// Scene-file errors name the file (`origin`) and the offending field or line, so that a
/// message read far from the call site (in Python, say) still says what to fix.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum SimError {
    /// A file could not be read or written.
    #[error("{origin}: {message}")]
    Io {
        /// The file (or other origin) involved.
        origin: String,
        /// What the operating system said.
        message: String,
    },
    /// A scene file is not valid TOML, or has unknown or missing keys (the message gives the
    /// line and column).
    #[error("{origin}: {message}")]
    Syntax {
        /// The file (or other origin) the text came from.
        origin: String,
        /// The parser's message, with line and column.
        message: String,
    },
    /// A scene field holds an impossible value (a non-positive size, a goal outside the
    /// area, a start inside an obstacle, ...).
    #[error("{origin}: field `{field}`: {message}")]
    InvalidField {
        /// The file (or other origin) the scene came from.
        origin: String,
        /// The offending field, as written in the file (`obstacles[2].size`).
        field: String,
        /// What is wrong with it.
        message: String,
    },
    /// `Scene::builtin` was asked for a name it does not know.
    #[error("unknown built-in scene `{name}`; built-in scenes are: {known}")]
    UnknownScene {
        /// The requested name.
        name: String,
        /// The names that exist, comma-separated.
        known: String,
    },
    /// A ROS map_server map (its YAML or its image) is malformed.
    #[error("{origin}: {location}: {message}")]
    Map {
        /// The YAML or image file.
        origin: String,
        /// Where in it (`line 3`, `key resolution`, `header`, ...).
        location: String,
        /// What is wrong.
        message: String,
    },
    /// A task or simulator parameter is invalid.
    #[error("invalid parameter `{name}` = {value}: {expected}")]
    InvalidParameter {
        /// Name of the parameter, as in the config struct.
        name: String,
        /// The rejected value, formatted.
        value: String,
        /// What would have been accepted.
        expected: String,
    },
    /// A configuration (JSON text or a JSON-like value) could not be read: unknown keys,
    /// wrong types.
    #[error("invalid {what} configuration: {message}")]
    Config {
        /// Which configuration (`grid task`, `wheels task`).
        what: &'static str,
        /// The parser's message.
        message: String,
    },
    /// The scene generator found no layout with a route for the robot's disk (the density is
    /// too high for the area).
    #[error(
        "no passable {kind} at density {density} after {attempts} attempts (no route for \
         the robot's 0.3 m disk from start to goal); lower the density"
    )]
    NoPassableScene {
        /// The kind of scene requested (`scatter`, `maze`, `office`).
        kind: &'static str,
        /// The requested density.
        density: f64,
        /// How many layouts were tried.
        attempts: usize,
    },
    /// An error from `ibsr-core` (a state space, an action index).
    #[error(transparent)]
    Core(#[from] ibsr_core::Error),
}

impl SimError {
    /// Builds [`SimError::InvalidParameter`].
    pub fn invalid(
        name: impl Into<String>,
        value: impl std::fmt::Display,
        expected: impl Into<String>,
    ) -> Self {
        SimError::InvalidParameter {
            name: name.into(),
            value: value.to_string(),
            expected: expected.into(),
        }
    }
}

impl From<SimError> for ibsr_core::Error {
    fn from(e: SimError) -> Self {
        match e {
            SimError::Core(inner) => inner,
            other => ibsr_core::Error::env(other),
        }
    }
}

/// The [`SimError::Config`] of configuration `what` that serde could not read.
pub(crate) fn config_error(what: &'static str) -> impl Fn(serde_json::Error) -> SimError {
    move |e| SimError::Config {
        what,
        message: e.to_string(),
    }
}

/// `Result` with [`SimError`] as its error type.
pub type Result<T, E = SimError> = std::result::Result<T, E>;

/// The largest magnitude of a task or simulator parameter (a length in m, a duration in s,
/// a gain, a reward, a noise level): far beyond any meaningful value, and small enough that
/// products and squares of such parameters stay finite, also in rapier's single precision
/// (`f32::MAX` ≈ 3.4·10³⁸), so that no accepted value turns into an infinity or a NaN.
pub const MAX_PARAMETER: f64 = 1e6;

/// Checks that a parameter is finite, strictly positive and at most [`MAX_PARAMETER`].
pub(crate) fn check_positive(name: &str, value: f64) -> Result<f64> {
    if value.is_finite() && value > 0.0 && value <= MAX_PARAMETER {
        Ok(value)
    } else {
        Err(SimError::invalid(
            name,
            value,
            format!("must be a finite number in (0, {MAX_PARAMETER}]"),
        ))
    }
}

/// Checks that a parameter is finite, not negative and at most [`MAX_PARAMETER`].
pub(crate) fn check_non_negative(name: &str, value: f64) -> Result<f64> {
    if (0.0..=MAX_PARAMETER).contains(&value) {
        Ok(value)
    } else {
        Err(SimError::invalid(
            name,
            value,
            format!("must be a finite number in [0, {MAX_PARAMETER}]"),
        ))
    }
}

/// Checks that a parameter is finite and at most [`MAX_PARAMETER`] in absolute value.
pub(crate) fn check_bounded(name: &str, value: f64) -> Result<f64> {
    if value.is_finite() && value.abs() <= MAX_PARAMETER {
        Ok(value)
    } else {
        Err(SimError::invalid(
            name,
            value,
            format!("must be a finite number in [-{MAX_PARAMETER}, {MAX_PARAMETER}]"),
        ))
    }
}

/// The most physics sub-steps one task step may take: a duration that needs more is rejected
/// rather than run (a step that long would hang the caller for minutes).
pub(crate) const MAX_SUBSTEPS_PER_STEP: f64 = 1e6;

/// Checks that `duration` (s, already checked finite and non-negative) spans at most
/// [`MAX_SUBSTEPS_PER_STEP`] physics sub-steps of `dt` (s, already validated).
pub(crate) fn check_substeps(name: &str, duration: f64, dt: f64) -> Result<f64> {
    if duration / dt <= MAX_SUBSTEPS_PER_STEP {
        Ok(duration)
    } else {
        Err(SimError::invalid(
            name,
            duration,
            format!("must span at most {MAX_SUBSTEPS_PER_STEP} physics sub-steps of {dt} s"),
        ))
    }
}
