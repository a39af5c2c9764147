//! Conversions between Python values and the plain Rust values core and sim take.

use numpy::ndarray::Array2;
use numpy::{
    AllowTypeChange, IntoPyArray, PyArray1, PyArray2, PyArrayDescrMethods, PyArrayLikeDyn,
    PyUntypedArray, PyUntypedArrayMethods,
};
use pyo3::exceptions::PyOverflowError;
use pyo3::prelude::*;
use pyo3::types::PyBool;

use crate::errors::{Kind, new_err};

/// An integer argument as Python gave it, before it is checked against its range: any
/// `int` (or object with `__index__`, such as a NumPy integer) of any size, or what it was
/// instead. Extraction never fails, so that the checks below name the parameter: a huge
/// value is out of range (not an `OverflowError`) and a float, str or bool is an
/// `InvalidTypeError` (not a bare `TypeError`). Values beyond ±2^127 saturate there (only
/// the message shows the saturated value; any range ibsr checks is far inside).
#[derive(Debug, Clone)]
pub enum Int {
    /// An integer.
    Value(i128),
    /// Not an integer: the name of its type.
    NotInt(String),
}

impl<'a, 'py> FromPyObject<'a, 'py> for Int {
    type Error = PyErr;

    fn extract(obj: Borrowed<'a, 'py, PyAny>) -> PyResult<Self> {
        let kind = || type_name(&obj);
        // bool is an int subclass in Python, and NumPy's bool has `__index__`: neither is a
        // count or an index.
        if obj.is_instance_of::<PyBool>() || kind() == "bool" {
            return Ok(Int::NotInt(kind()));
        }
        match obj.extract::<i128>() {
            Ok(v) => Ok(Int::Value(v)),
            Err(e) if e.is_instance_of::<PyOverflowError>(obj.py()) => {
                let negative = obj.lt(0i32)?;
                Ok(Int::Value(if negative { i128::MIN } else { i128::MAX }))
            }
            Err(_) => Ok(Int::NotInt(kind())),
        }
    }
}

impl Int {
    /// The integer, or `InvalidTypeError` naming `name` if it was not one.
    pub fn get(&self, name: &str) -> PyResult<i128> {
        match self {
            Int::Value(v) => Ok(*v),
            Int::NotInt(t) => Err(new_err(
                Kind::InvalidType,
                format!("invalid parameter `{name}`: expected an integer, got {t}"),
            )),
        }
    }
}

/// A scalar argument as Python gave it, before it is checked: the value, or why it is not
/// one. Extraction never fails, so that [`Arg::get`] names the parameter, as for [`Int`]:
/// a value of another type is an `InvalidTypeError` naming the parameter, what it must be
/// and the type given (never the value itself, which may be a long or private string).
#[derive(Debug, Clone)]
pub enum Arg<T> {
    /// A value of the right type.
    Value(T),
    /// Not of the right type: the name of its type.
    NotOfType(String),
    /// Of the right type, but with no value of `T` (an integer beyond the float range, a
    /// string that is not valid Unicode): what is wrong, for the message.
    Unrepresentable(&'static str),
}

/// A real-number argument (docs/design.md §12): a Python `float` or `int`, a NumPy floating
/// or integer scalar, or any other `numbers.Real` (`fractions.Fraction`); not a bool (nor
/// NumPy's), a str, a complex, `None`, or an array (0-d arrays included).
pub type Float = Arg<f64>;
/// A flag argument: `True`/`False` or a NumPy bool; not an integer, not a str.
pub type Flag = Arg<bool>;
/// A string argument: a `str`, nothing else (a name is not parsed out of another type).
pub type Text = Arg<String>;
/// A file-system path argument: a `str` or an `os.PathLike` giving one.
pub type FsPath = Arg<std::path::PathBuf>;

/// What [`Arg`] can hold, and how it is recognised.
pub trait Scalar: Sized {
    /// What the argument must be, for the message ("a real number").
    const EXPECTED: &'static str;
    /// The value of `obj`, or why it is not one.
    fn convert(obj: Borrowed<'_, '_, PyAny>) -> Arg<Self>;
}

/// The name of `obj`'s type, for messages ("?" if even that cannot be read).
pub fn type_name(obj: &Bound<'_, PyAny>) -> String {
    obj.get_type()
        .name()
        .map(|n| n.to_string())
        .unwrap_or_else(|_| "?".into())
}

/// `numbers.Real`, imported once.
static REAL: pyo3::sync::PyOnceLock<Py<pyo3::types::PyType>> = pyo3::sync::PyOnceLock::new();

impl Scalar for f64 {
    const EXPECTED: &'static str = "a real number (int or float, not bool)";

    fn convert(obj: Borrowed<'_, '_, PyAny>) -> Arg<Self> {
        use pyo3::types::{PyFloat, PyInt};
        // bool is an int (and numbers.Real) in Python, and NumPy's bool converts: `True` is
        // not a reward or a length.
        if obj.is_instance_of::<PyBool>() || type_name(&obj) == "bool" {
            return Arg::NotOfType(type_name(&obj));
        }
        let real = obj.is_instance_of::<PyFloat>()
            || obj.is_instance_of::<PyInt>()
            || REAL
                .import(obj.py(), "numbers", "Real")
                .and_then(|real| obj.is_instance(real))
                .unwrap_or(false);
        if !real {
            return Arg::NotOfType(type_name(&obj));
        }
        match obj.extract::<f64>() {
            Ok(v) => Arg::Value(v),
            // An int beyond ±1.8e308 (OverflowError), or a Real whose __float__ fails.
            Err(_) => Arg::Unrepresentable("a number beyond the range of a float (±1.8e308)"),
        }
    }
}

impl Scalar for bool {
    const EXPECTED: &'static str = "a bool";

    fn convert(obj: Borrowed<'_, '_, PyAny>) -> Arg<Self> {
        // pyo3's conversion takes `bool` and NumPy's bool only (not 0/1, not a str).
        obj.extract::<bool>()
            .map_or_else(|_| Arg::NotOfType(type_name(&obj)), Arg::Value)
    }
}

impl Scalar for String {
    const EXPECTED: &'static str = "a str";

    fn convert(obj: Borrowed<'_, '_, PyAny>) -> Arg<Self> {
        match obj.cast::<pyo3::types::PyString>() {
            Ok(s) => s.to_str().map_or(
                Arg::Unrepresentable("a str that is not valid Unicode (a lone surrogate)"),
                |s| Arg::Value(s.to_owned()),
            ),
            Err(_) => Arg::NotOfType(type_name(&obj)),
        }
    }
}

impl Scalar for std::path::PathBuf {
    const EXPECTED: &'static str = "a path (str or os.PathLike)";

    fn convert(obj: Borrowed<'_, '_, PyAny>) -> Arg<Self> {
        // pyo3's conversion calls os.fspath: str and os.PathLike (surrogate-escaped bytes of
        // the file system's encoding included), not bytes.
        obj.extract::<std::path::PathBuf>()
            .map_or_else(|_| Arg::NotOfType(type_name(&obj)), Arg::Value)
    }
}

impl<'a, 'py, T: Scalar> FromPyObject<'a, 'py> for Arg<T> {
    type Error = PyErr;

    fn extract(obj: Borrowed<'a, 'py, PyAny>) -> PyResult<Self> {
        Ok(T::convert(obj))
    }
}

impl<T> Arg<T> {
    /// The value, or an error naming `name`: `InvalidTypeError` for a value of another type,
    /// `InvalidParameterError` for one of this type that has no value of `T`.
    pub fn get(self, name: &str) -> PyResult<T>
    where
        T: Scalar,
    {
        match self {
            Arg::Value(v) => Ok(v),
            Arg::NotOfType(t) => Err(new_err(
                Kind::InvalidType,
                format!(
                    "invalid parameter `{name}`: expected {}, got {t}",
                    T::EXPECTED
                ),
            )),
            Arg::Unrepresentable(what) => Err(new_err(
                Kind::InvalidParameter,
                format!("invalid parameter `{name}`: {what}"),
            )),
        }
    }

    /// An argument holding `value` (a signature's default).
    pub fn of(value: impl Into<T>) -> Self {
        Arg::Value(value.into())
    }
}

/// A keyword dict argument (`params`, `agent_params`), or `InvalidTypeError` naming it.
/// `None` is no dict.
pub fn dict<'a, 'py>(
    name: &str,
    value: Option<&'a Bound<'py, PyAny>>,
) -> PyResult<Option<&'a Bound<'py, pyo3::types::PyDict>>> {
    match value {
        None => Ok(None),
        Some(v) if v.is_none() => Ok(None),
        Some(v) => v.cast::<pyo3::types::PyDict>().map(Some).map_err(|_| {
            new_err(
                Kind::InvalidType,
                format!(
                    "invalid parameter `{name}`: expected a dict or None, got {}",
                    type_name(v)
                ),
            )
        }),
    }
}

/// A sequence of integers (`sizes`, `features`): a list, tuple or 1-D integer array of
/// [`Int`]s. A str, bytes, dict or set (iterable, but not sequences of integers) is an
/// `InvalidTypeError` naming `name`, as is an element that is not an integer.
pub fn int_sequence(name: &str, value: &Bound<'_, PyAny>) -> PyResult<Vec<i128>> {
    use pyo3::types::{PyList, PySequence, PyString, PyTuple};
    let not_sequence = || {
        new_err(
            Kind::InvalidType,
            format!(
                "invalid parameter `{name}`: expected a sequence of integers, got {}",
                type_name(value)
            ),
        )
    };
    let sequence = value.is_instance_of::<PyList>()
        || value.is_instance_of::<PyTuple>()
        || value.cast::<PyUntypedArray>().is_ok_and(|a| a.ndim() == 1)
        || (value.cast::<PySequence>().is_ok()
            && !value.is_instance_of::<PyString>()
            && !value.is_instance_of::<pyo3::types::PyBytes>()
            && !value.is_instance_of::<pyo3::types::PyByteArray>());
    if !sequence {
        return Err(not_sequence());
    }
    let items = value.try_iter().map_err(|_| not_sequence())?;
    let mut out = Vec::new();
    for item in items {
        let item = item?;
        out.push(Int::extract(item.as_borrowed())?.get(name)?);
    }
    Ok(out)
}

/// A bytes argument: `bytes` or `bytearray` (copied), or `InvalidTypeError` naming `name`
/// (not a str, and not a list of integers or an int, which `bytes()` would also take).
pub fn byte_string(name: &str, value: &Bound<'_, PyAny>) -> PyResult<Vec<u8>> {
    use pyo3::types::{PyByteArray, PyBytes};
    if let Ok(b) = value.cast::<PyBytes>() {
        return Ok(b.as_bytes().to_vec());
    }
    if let Ok(b) = value.cast::<PyByteArray>() {
        return Ok(b.to_vec());
    }
    Err(new_err(
        Kind::InvalidType,
        format!(
            "invalid parameter `{name}`: expected bytes or bytearray, got {}",
            type_name(value)
        ),
    ))
}

/// A seed: an integer in `[0, 2^64)`; anything else is an `InvalidParameterError` (an
/// `InvalidTypeError` if it is not an integer), not an `OverflowError`.
#[derive(Debug, Clone, Copy)]
pub struct Seed(pub u64);

impl<'a, 'py> FromPyObject<'a, 'py> for Seed {
    type Error = PyErr;

    fn extract(obj: Borrowed<'a, 'py, PyAny>) -> PyResult<Self> {
        let v = Int::extract(obj)?.get("seed")?;
        u64::try_from(v).map(Seed).map_err(|_| {
            new_err(
                Kind::InvalidParameter,
                format!("invalid parameter `seed` = {v}: must be an integer in [0, 2^64)"),
            )
        })
    }
}

/// A state index from Python: negative or huge values are out of range, not an
/// `OverflowError`.
pub fn state_index(state: &Int, n_states: usize) -> PyResult<usize> {
    let state = state.get("state")?;
    usize::try_from(state)
        .ok()
        .filter(|&s| s < n_states)
        .ok_or_else(|| {
            new_err(
                Kind::StateOutOfRange,
                format!("state {state} out of range: the state space has {n_states} states"),
            )
        })
}

/// An action index from Python: negative or huge values are out of range, not an
/// `OverflowError`.
pub fn action_index(action: &Int, n_actions: usize) -> PyResult<usize> {
    let action = action.get("action")?;
    usize::try_from(action)
        .ok()
        .filter(|&a| a < n_actions)
        .ok_or_else(|| {
            new_err(
                Kind::ActionOutOfRange,
                format!("action {action} out of range: there are {n_actions} actions"),
            )
        })
}

/// Index `value` of parameter `name` below `n` (`what` are the counted things, "states" or
/// "actions"): out of range is an error of `kind` naming the parameter.
pub fn index_below(name: &str, value: &Int, n: usize, kind: Kind, what: &str) -> PyResult<usize> {
    let v = value.get(name)?;
    usize::try_from(v).ok().filter(|&i| i < n).ok_or_else(|| {
        new_err(
            kind,
            format!("{name} {v} out of range: there are {n} {what}"),
        )
    })
}

/// A non-negative count or size (`name` says which, for the message).
pub fn count(name: &str, value: &Int) -> PyResult<usize> {
    let value = value.get(name)?;
    usize::try_from(value).map_err(|_| {
        let expected = if value < 0 {
            "must be >= 0".to_string()
        } else {
            format!("must be at most {}", usize::MAX)
        };
        new_err(
            Kind::InvalidParameter,
            format!("invalid parameter `{name}` = {value}: {expected}"),
        )
    })
}

/// A count of at most `limit` (what the request can need; docs/design.md §9), checked before
/// anything of that size is allocated.
pub fn bounded_count(name: &str, value: &Int, limit: usize) -> PyResult<usize> {
    let n = count(name, value)?;
    if n > limit {
        return Err(new_err(
            Kind::InvalidParameter,
            format!("invalid parameter `{name}` = {n}: must be at most {limit}"),
        ));
    }
    Ok(n)
}

/// Any array-like of numbers as `f64` values in C order, with its shape.
///
/// Only real numbers are numbers here: an array (or a list NumPy reads as one) of complex,
/// bool, str or object values is an `InvalidTypeError` naming `name`, not converted (NumPy
/// would drop imaginary parts, read `True` as 1 and parse `"1.5"`).
pub fn f64_array(name: &str, value: &Bound<'_, PyAny>) -> PyResult<(Vec<f64>, Vec<usize>)> {
    let not_numbers = |what: String| {
        new_err(
            Kind::InvalidType,
            format!("invalid parameter `{name}`: expected an array of real numbers, got {what}"),
        )
    };
    let untyped = match value.cast::<PyUntypedArray>() {
        Ok(a) => a.clone(),
        Err(_) => {
            let asarray = value.py().import("numpy")?.getattr("asarray")?;
            let converted = asarray
                .call1((value,))
                .map_err(|e| not_numbers(format!("a value NumPy cannot read as an array ({e})")))?;
            converted
                .cast_into::<PyUntypedArray>()
                .map_err(|_| not_numbers("a value NumPy cannot read as an array".into()))?
        }
    };
    let dtype = untyped.dtype();
    if !matches!(dtype.kind(), b'f' | b'i' | b'u') {
        return Err(not_numbers(format!("dtype {}", dtype.str()?)));
    }
    let array: PyArrayLikeDyn<'_, f64, AllowTypeChange> = untyped
        .extract()
        .map_err(|e| not_numbers(format!("an array NumPy cannot convert ({e})")))?;
    let view = array.as_array();
    let shape = view.shape().to_vec();
    Ok((view.iter().copied().collect(), shape))
}

/// A `(rows, cols)` table from any array-like, checked to have exactly that shape.
pub fn f64_table(
    name: &str,
    value: &Bound<'_, PyAny>,
    rows: usize,
    cols: usize,
) -> PyResult<Vec<f64>> {
    let (data, shape) = f64_array(name, value)?;
    if shape != [rows, cols] {
        return Err(new_err(
            Kind::ShapeMismatch,
            format!("shape mismatch for `{name}`: expected ({rows}, {cols}), got {shape:?}"),
        ));
    }
    Ok(data)
}

/// A 1-D vector from any array-like.
pub fn f64_vector(name: &str, value: &Bound<'_, PyAny>) -> PyResult<Vec<f64>> {
    let (data, shape) = f64_array(name, value)?;
    if shape.len() != 1 {
        return Err(new_err(
            Kind::ShapeMismatch,
            format!("shape mismatch for `{name}`: expected a 1-D array, got shape {shape:?}"),
        ));
    }
    Ok(data)
}

/// A row-major `rows × cols` slice as a new NumPy array.
pub fn table_to_numpy<'py>(
    py: Python<'py>,
    data: &[f64],
    rows: usize,
    cols: usize,
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let array = Array2::from_shape_vec((rows, cols), data.to_vec())
        .map_err(|e| new_err(Kind::ShapeMismatch, e.to_string()))?;
    Ok(array.into_pyarray(py))
}

/// A slice as a new 1-D NumPy array.
pub fn vector_to_numpy<'py>(py: Python<'py>, data: &[f64]) -> Bound<'py, PyArray1<f64>> {
    PyArray1::from_slice(py, data)
}

/// A dict of configuration values as the JSON-like value Rust's configurations deserialise
/// from (through `pythonize`), after checking that no float anywhere inside is NaN or
/// infinite: such a value is an `InvalidParameterError` naming its path
/// (`reward.goal_reward`, `sonar_bounds[0]`), and a value that is not plain data a
/// `ConfigError`.
pub fn config_value(
    what: &str,
    value: &Bound<'_, pyo3::types::PyDict>,
) -> PyResult<serde_json::Value> {
    check_finite("", value.as_any())?;
    pythonize::depythonize(value.as_any()).map_err(|e| {
        new_err(
            Kind::Config,
            format!(
                "{what} must be JSON-like data (dicts, lists, str, int, float, bool, None): {e}"
            ),
        )
    })
}

fn check_finite(path: &str, value: &Bound<'_, PyAny>) -> PyResult<()> {
    use pyo3::types::{PyDict, PyFloat, PyList, PyTuple};
    if let Ok(d) = value.cast::<PyDict>() {
        for (k, v) in d.iter() {
            let key = k.str()?.to_string();
            let sub = if path.is_empty() {
                key
            } else {
                format!("{path}.{key}")
            };
            check_finite(&sub, &v)?;
        }
    } else if value.is_instance_of::<PyList>() || value.is_instance_of::<PyTuple>() {
        for (i, v) in value.try_iter()?.enumerate() {
            check_finite(&format!("{path}[{i}]"), &v?)?;
        }
    } else if value.is_instance_of::<PyFloat>() {
        let x: f64 = value.extract()?;
        if !x.is_finite() {
            return Err(new_err(
                Kind::InvalidParameter,
                format!("invalid parameter `{path}` = {x}: must be finite"),
            ));
        }
    }
    Ok(())
}
