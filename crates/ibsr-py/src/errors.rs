//! The Python exception hierarchy of ibsr, and the one place Rust errors become Python ones.
//!
//! Every exception derives from `ibsr.IbsrError`; those that describe a bad argument also
//! derive from `ValueError`, so `except ValueError` keeps working for callers who do not know
//! ibsr. The classes are built once per interpreter with `type(name, bases, namespace)`,
//! because an exception with two bases cannot be declared with `create_exception!`.

use pyo3::exceptions::{PyException, PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::sync::PyOnceLock;
use pyo3::types::{PyDict, PyTuple, PyType};

/// Which Python exception class a Rust error becomes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Kind {
    /// `IbsrError`: the root of the hierarchy.
    Ibsr,
    /// `InvalidParameterError`: a parameter outside its allowed range, or not finite.
    InvalidParameter,
    /// `StateOutOfRangeError`: a state index not below the number of states.
    StateOutOfRange,
    /// `ActionOutOfRangeError`: an action index not below the number of actions.
    ActionOutOfRange,
    /// `InvalidFeaturesError`: a feature tuple that does not fit the state space.
    InvalidFeatures,
    /// `StateSpaceSizeError`: a state space that is empty or too large to allocate.
    StateSpaceSize,
    /// `ShapeMismatchError`: an array of the wrong shape or length.
    ShapeMismatch,
    /// `ConfigError`: an unknown agent name, unknown parameter, or malformed configuration.
    Config,
    /// `SceneError`: a scene file that cannot be read or describes an impossible scene.
    Scene,
    /// `EnvError`: an environment that could not be reset or stepped.
    Env,
    /// `PersistError`: a saved agent that cannot be written, or read back intact.
    Persist,
}

/// (kind, class name, value-error?, docstring) for every class, parents before children.
const SPECS: [(Kind, &str, bool, &str); 11] = [
    (
        Kind::Ibsr,
        "IbsrError",
        false,
        "Base class of every error raised by ibsr.",
    ),
    (
        Kind::InvalidParameter,
        "InvalidParameterError",
        true,
        "A numeric parameter is outside its allowed range or not finite (the message names it).",
    ),
    (
        Kind::StateOutOfRange,
        "StateOutOfRangeError",
        true,
        "A state index is negative or not below the number of states.",
    ),
    (
        Kind::ActionOutOfRange,
        "ActionOutOfRangeError",
        true,
        "An action index is negative or not below the number of actions.",
    ),
    (
        Kind::InvalidFeatures,
        "InvalidFeaturesError",
        true,
        "A feature tuple has the wrong length or a value too large for its input variable.",
    ),
    (
        Kind::StateSpaceSize,
        "StateSpaceSizeError",
        true,
        "A state space (or Q table) that is empty, overflows, or would not fit in memory.",
    ),
    (
        Kind::ShapeMismatch,
        "ShapeMismatchError",
        true,
        "An array whose shape or length does not match what it must agree with.",
    ),
    (
        Kind::Config,
        "ConfigError",
        true,
        "An unknown agent or task name, an unknown parameter, or a malformed configuration.",
    ),
    (
        Kind::Scene,
        "SceneError",
        true,
        "A scene file that cannot be read or parsed, or that describes an impossible scene.",
    ),
    (
        Kind::Env,
        "EnvError",
        false,
        "An environment that could not be reset or stepped.",
    ),
    (
        Kind::Persist,
        "PersistError",
        false,
        "A saved agent that could not be written, or is truncated, corrupt or mismatched.",
    ),
];

/// The created classes, indexed like [`SPECS`].
static CLASSES: PyOnceLock<Vec<Py<PyType>>> = PyOnceLock::new();

fn create_classes(py: Python<'_>) -> PyResult<Vec<Py<PyType>>> {
    let type_ = py.get_type::<PyType>();
    let mut classes: Vec<Py<PyType>> = Vec::with_capacity(SPECS.len());
    for (kind, name, value_error, doc) in SPECS {
        let bases = if kind == Kind::Ibsr {
            PyTuple::new(py, [py.get_type::<PyException>()])?
        } else {
            let root = classes[0].bind(py).clone();
            if value_error {
                PyTuple::new(py, [root, py.get_type::<PyValueError>()])?
            } else {
                PyTuple::new(py, [root])?
            }
        };
        let namespace = PyDict::new(py);
        namespace.set_item("__module__", "ibsr")?;
        namespace.set_item("__doc__", doc)?;
        let class = type_.call1((name, bases, namespace))?;
        classes.push(class.cast_into::<PyType>()?.unbind());
    }
    Ok(classes)
}

/// The Python class of `kind`.
pub fn class(py: Python<'_>, kind: Kind) -> PyResult<Bound<'_, PyType>> {
    let classes = CLASSES.get_or_try_init(py, || create_classes(py))?;
    let i = SPECS.iter().position(|s| s.0 == kind).unwrap_or(0);
    Ok(classes[i].bind(py).clone())
}

/// A Python exception of class `kind` with `message`.
pub fn new_err(kind: Kind, message: impl Into<String>) -> PyErr {
    let message = message.into();
    Python::attach(|py| match class(py, kind) {
        Ok(cls) => PyErr::from_type(cls, message),
        // Only reachable if the interpreter cannot create a class at all.
        Err(e) => PyRuntimeError::new_err(format!("{message} (and: {e})")),
    })
}

/// Adds every exception class to the module.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    for (kind, name, _, _) in SPECS {
        m.add(name, class(m.py(), kind)?)?;
    }
    Ok(())
}

/// The exception class that stands for a core error.
pub fn kind_of_core(e: &ibsr_core::Error) -> Kind {
    use ibsr_core::Error as E;
    match e {
        E::InvalidParameter { .. } => Kind::InvalidParameter,
        E::StateOutOfRange { .. } => Kind::StateOutOfRange,
        E::ActionOutOfRange { .. } => Kind::ActionOutOfRange,
        E::InvalidFeatures { .. } => Kind::InvalidFeatures,
        E::InvalidSize(_) => Kind::StateSpaceSize,
        E::ShapeMismatch { .. } => Kind::ShapeMismatch,
        E::Env(_) => Kind::Env,
        E::Io { .. } | E::InvalidFile { .. } => Kind::Persist,
        E::InvalidConfig(_) => Kind::Config,
        _ => Kind::Ibsr,
    }
}

/// Converts a core error into its Python exception. An environment error that a simulator
/// task raised becomes that sim error's own exception and message.
pub fn core_err(e: ibsr_core::Error) -> PyErr {
    let e = match e {
        ibsr_core::Error::Env(source) => match source.downcast::<ibsr_sim::SimError>() {
            Ok(sim) => return sim_err(*sim),
            Err(source) => ibsr_core::Error::Env(source),
        },
        e => e,
    };
    new_err(kind_of_core(&e), e.to_string())
}

/// The exception class that stands for a sim error.
pub fn kind_of_sim(e: &ibsr_sim::SimError) -> Kind {
    use ibsr_sim::SimError as E;
    match e {
        E::Io { .. }
        | E::Syntax { .. }
        | E::InvalidField { .. }
        | E::UnknownScene { .. }
        | E::Map { .. }
        | E::NoPassableScene { .. } => Kind::Scene,
        E::InvalidParameter { .. } => Kind::InvalidParameter,
        E::Config { .. } => Kind::Config,
        E::Core(core) => kind_of_core(core),
        _ => Kind::Ibsr,
    }
}

/// Converts a sim error into its Python exception.
pub fn sim_err(e: ibsr_sim::SimError) -> PyErr {
    new_err(kind_of_sim(&e), e.to_string())
}

/// Converts a task-building error into its Python exception.
pub fn build_err(e: ibsr_sim::BuildError) -> PyErr {
    use ibsr_sim::BuildError as B;
    match e {
        B::Sim(e) => sim_err(e),
        B::Core(e) => core_err(e),
        B::UnknownKind(_) | B::GridWorldParams(_) => new_err(Kind::Config, e.to_string()),
        _ => new_err(Kind::Ibsr, e.to_string()),
    }
}

/// `?`-friendly conversion of core results.
pub trait IntoPyResult<T> {
    /// Maps the error into its Python exception.
    fn py(self) -> PyResult<T>;
}

impl<T> IntoPyResult<T> for ibsr_core::Result<T> {
    fn py(self) -> PyResult<T> {
        self.map_err(core_err)
    }
}

impl<T> IntoPyResult<T> for Result<T, ibsr_sim::SimError> {
    fn py(self) -> PyResult<T> {
        self.map_err(sim_err)
    }
}

/// Runs `f` with the GIL released, turning a panic (a bug: no user input should cause one)
/// into an `IbsrError` instead of letting it unwind into the interpreter.
pub fn detach_guarded<T, F>(py: Python<'_>, f: F) -> PyResult<T>
where
    F: FnOnce() -> T + Send,
    T: Send,
{
    py.detach(|| std::panic::catch_unwind(std::panic::AssertUnwindSafe(f)))
        .map_err(|payload| {
            let what = payload
                .downcast_ref::<&str>()
                .map(|s| s.to_string())
                .or_else(|| payload.downcast_ref::<String>().cloned())
                .unwrap_or_else(|| "unknown panic".into());
            new_err(
                Kind::Ibsr,
                format!("internal error in ibsr (please report it): {what}"),
            )
        })
}
