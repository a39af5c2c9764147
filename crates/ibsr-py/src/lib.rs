//! Python bindings of ibsr: the extension module `ibsr._core`.
//!
//! Thin wrappers only: every algorithm lives in `ibsr-core` (learning) or `ibsr-sim`
//! (physics); this crate converts values, maps errors once (`errors`), and releases the GIL
//! around every call that runs for long.
#![warn(missing_docs)]

use pyo3::prelude::*;

mod agent;
mod convert;
mod errors;
mod exclusive;
mod experiment;
mod learners;
mod limits;
mod py_task;
mod record;
mod render;
mod scene;
mod select;
mod space;
mod vec_env;

/// The native core of the `ibsr` Python package.
#[pymodule]
fn _core(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    load_numpy_api(m.py())?;
    errors::register(m)?;
    limits::register(m)?;
    m.add_class::<space::PyStateSpace>()?;
    m.add_class::<learners::PyQLearning>()?;
    m.add_class::<learners::PyTrueOnlineSarsa>()?;
    m.add_function(wrap_pyfunction!(select::boltzmann, m)?)?;
    m.add_class::<agent::PyAgent>()?;
    m.add_class::<scene::PyScene>()?;
    m.add_class::<py_task::PyTask>()?;
    m.add_class::<vec_env::PyVecTask>()?;
    m.add_function(wrap_pyfunction!(experiment::run_experiment, m)?)?;
    m.add_class::<experiment::PyCancelToken>()?;
    Ok(())
}

/// Loads NumPy's C API now, while the module is imported: the `numpy` crate loads it on
/// first use and panics if that fails, which it does when the import it runs is interrupted
/// (a Ctrl-C during the first `run_experiment` of a process became a `PanicException`).
/// The imports are done here first, so that an interrupt is raised as the
/// `KeyboardInterrupt` it is; then the first array, with the API cached by those imports.
fn load_numpy_api(py: Python<'_>) -> PyResult<()> {
    let numpy = py.import("numpy")?;
    py.import("numpy.lib")?;
    let major: u32 = numpy
        .getattr("__version__")?
        .extract::<String>()?
        .split('.')
        .next()
        .and_then(|m| m.parse().ok())
        .unwrap_or(2);
    py.import(if major >= 2 {
        "numpy._core.multiarray"
    } else {
        "numpy.core.multiarray"
    })?;
    std::panic::catch_unwind(|| {
        numpy::PyArray1::<f64>::zeros(py, 0, false);
    })
    .map_err(|payload| {
        pyo3::exceptions::PyImportError::new_err(format!(
            "ibsr cannot use NumPy's C API: {}",
            errors::panic_err(payload.as_ref())
        ))
    })
}
