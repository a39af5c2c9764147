//! The Python exception hierarchy of ibsr, and the one place Rust errors become Python ones.
//!
//! Every exception derives from `ibsr.IbsrError`; those that describe a bad argument also
//! derive from `ValueError` (`TypeError` for an argument of the wrong type, `RuntimeError`
//! for an object busy in another thread), so the usual `except` keeps working for callers
//! who do not know ibsr. The classes are built once per interpreter with `type(name, bases, namespace)`,
//! because an exception with two bases cannot be declared with `create_exception!`.

use pyo3::exceptions::{PyException, PyRuntimeError, PyTypeError, PyValueError};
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
    /// `InvalidTypeError`: an argument of the wrong type (also a `TypeError`).
    InvalidType,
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
    /// `BusyError`: an object in use by another thread's call (also a `RuntimeError`).
    Busy,
    /// `CancelledError`: runs stopped because their cancel token was set.
    Cancelled,
}

/// The built-in exception a class also derives from, so that callers who do not know ibsr
/// catch it with the usual `except`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Builtin {
    Value,
    Type,
    Runtime,
}

/// One class: its kind, name, ibsr parent (None: the root), built-in second base, docstring.
type Spec = (
    Kind,
    &'static str,
    Option<Kind>,
    Option<Builtin>,
    &'static str,
);

/// Every class, parents before children.
const SPECS: [Spec; 14] = [
    (
        Kind::Ibsr,
        "IbsrError",
        None,
        None,
        "Base class of every error raised by ibsr.",
    ),
    (
        Kind::InvalidParameter,
        "InvalidParameterError",
        Some(Kind::Ibsr),
        Some(Builtin::Value),
        "A numeric parameter is outside its allowed range or not finite (the message names it).",
    ),
    (
        Kind::InvalidType,
        "InvalidTypeError",
        Some(Kind::InvalidParameter),
        Some(Builtin::Type),
        "An argument of the wrong type (the message names it, what it must be and the type \
         given): a float, str or bool where an integer is expected, a bool or str where a real \
         number is, an int where a bool or str is, a complex, str, bool or object array where \
         numbers are (also a TypeError).",
    ),
    (
        Kind::StateOutOfRange,
        "StateOutOfRangeError",
        Some(Kind::Ibsr),
        Some(Builtin::Value),
        "A state index is negative or not below the number of states.",
    ),
    (
        Kind::ActionOutOfRange,
        "ActionOutOfRangeError",
        Some(Kind::Ibsr),
        Some(Builtin::Value),
        "An action index is negative or not below the number of actions.",
    ),
    (
        Kind::InvalidFeatures,
        "InvalidFeaturesError",
        Some(Kind::Ibsr),
        Some(Builtin::Value),
        "A feature tuple has the wrong length or a value too large for its input variable.",
    ),
    (
        Kind::StateSpaceSize,
        "StateSpaceSizeError",
        Some(Kind::Ibsr),
        Some(Builtin::Value),
        "A state space (or Q table) that is empty, overflows, or would not fit in memory.",
    ),
    (
        Kind::ShapeMismatch,
        "ShapeMismatchError",
        Some(Kind::Ibsr),
        Some(Builtin::Value),
        "An array whose shape or length does not match what it must agree with.",
    ),
    (
        Kind::Config,
        "ConfigError",
        Some(Kind::Ibsr),
        Some(Builtin::Value),
        "An unknown agent or task name, an unknown parameter, or a malformed configuration.",
    ),
    (
        Kind::Scene,
        "SceneError",
        Some(Kind::Ibsr),
        Some(Builtin::Value),
        "A scene file that cannot be read or parsed, or that describes an impossible scene.",
    ),
    (
        Kind::Env,
        "EnvError",
        Some(Kind::Ibsr),
        None,
        "An environment that could not be reset or stepped.",
    ),
    (
        Kind::Persist,
        "PersistError",
        Some(Kind::Ibsr),
        None,
        "A saved agent that could not be written, or is truncated, corrupt or mismatched.",
    ),
    (
        Kind::Busy,
        "BusyError",
        Some(Kind::Ibsr),
        Some(Builtin::Runtime),
        "An Agent, Task or VecTask used by another thread's call (or re-entered from a \
         callback) while that call runs: one call at a time per object (also a RuntimeError).",
    ),
    (
        Kind::Cancelled,
        "CancelledError",
        Some(Kind::Ibsr),
        None,
        "Runs stopped early because their cancel token was set (another thread was \
         interrupted); the runs finished before that are its `finished_runs` attribute, a \
         list of (run index, record) pairs.",
    ),
];

/// The created classes, indexed like [`SPECS`].
static CLASSES: PyOnceLock<Vec<Py<PyType>>> = PyOnceLock::new();

fn index_of(kind: Kind) -> usize {
    SPECS.iter().position(|s| s.0 == kind).unwrap_or(0)
}

fn create_classes(py: Python<'_>) -> PyResult<Vec<Py<PyType>>> {
    let type_ = py.get_type::<PyType>();
    let mut classes: Vec<Py<PyType>> = Vec::with_capacity(SPECS.len());
    for (_, name, parent, builtin, doc) in SPECS {
        let first = match parent {
            // Parents come first in SPECS, so the parent's class exists already.
            Some(p) => classes
                .get(index_of(p))
                .map(|c| c.bind(py).clone())
                .ok_or_else(|| PyRuntimeError::new_err(format!("{name}: parent not built")))?,
            None => py.get_type::<PyException>(),
        };
        let bases = match builtin {
            None => PyTuple::new(py, [first])?,
            Some(Builtin::Value) => PyTuple::new(py, [first, py.get_type::<PyValueError>()])?,
            Some(Builtin::Type) => PyTuple::new(py, [first, py.get_type::<PyTypeError>()])?,
            Some(Builtin::Runtime) => PyTuple::new(py, [first, py.get_type::<PyRuntimeError>()])?,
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
    classes
        .get(index_of(kind))
        .map(|c| c.bind(py).clone())
        .ok_or_else(|| PyRuntimeError::new_err("ibsr's exception classes are incomplete"))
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
    for (kind, name, _, _, _) in SPECS {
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
        E::Cancelled => Kind::Cancelled,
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
        .map_err(|payload| panic_err(payload.as_ref()))
}

/// The `IbsrError` that stands for a caught panic (its payload is the panic's message).
pub fn panic_err(payload: &(dyn std::any::Any + Send)) -> PyErr {
    let what = payload
        .downcast_ref::<&str>()
        .map(|s| s.to_string())
        .or_else(|| payload.downcast_ref::<String>().cloned())
        .unwrap_or_else(|| "unknown panic".into());
    new_err(
        Kind::Ibsr,
        format!("internal error in ibsr (please report it): {what}"),
    )
}
