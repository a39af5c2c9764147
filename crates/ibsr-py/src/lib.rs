//! Python bindings of ibsr: the extension module `ibsr._core`.
use pyo3::prelude::*;

/// The native core of the `ibsr` Python package.
#[pymodule]
fn _core(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
