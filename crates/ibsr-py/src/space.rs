//! `ibsr.StateSpace`: factored discrete state spaces.

use pyo3::prelude::*;
use pyo3::types::PyTuple;

use crate::convert::{count, state_index};
use crate::errors::IntoPyResult;

/// A state space of n discrete input variables x_1..x_n with sizes k_1..k_n.
///
/// States are numbered by a mixed-radix index with the first variable varying fastest:
/// ``index = x_1 + k_1 * (x_2 + k_2 * (x_3 + ...))``.
///
/// Raises StateSpaceSizeError if `sizes` is empty, holds a 0, or gives too many states.
#[pyclass(module = "ibsr._core", name = "StateSpace", frozen, eq)]
#[derive(Clone, PartialEq)]
pub struct PyStateSpace {
    pub inner: ibsr_core::StateSpace,
}

#[pymethods]
impl PyStateSpace {
    #[new]
    #[pyo3(signature = (sizes))]
    fn new(sizes: Vec<i64>) -> PyResult<Self> {
        let sizes = sizes
            .into_iter()
            .map(|k| count("sizes", k))
            .collect::<PyResult<Vec<_>>>()?;
        Ok(Self {
            inner: ibsr_core::StateSpace::new(sizes).py()?,
        })
    }

    /// Number of states k_1 * ... * k_n.
    #[getter]
    fn n_states(&self) -> usize {
        self.inner.n_states()
    }

    /// Number of input variables n.
    #[getter]
    fn n_inputs(&self) -> usize {
        self.inner.n_inputs()
    }

    /// Sizes k_1..k_n of the input variables.
    #[getter]
    fn sizes<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyTuple>> {
        PyTuple::new(py, self.inner.sizes())
    }

    /// The state index of a feature tuple (one value per input variable).
    ///
    /// Raises InvalidFeaturesError if the tuple has the wrong length or a value out of range.
    fn index(&self, features: Vec<i64>) -> PyResult<usize> {
        let fs: Vec<usize> = features
            .iter()
            .map(|&x| usize::try_from(x).unwrap_or(usize::MAX))
            .collect();
        self.inner.index(&fs).map_err(|e| {
            if features.iter().any(|&x| x < 0) {
                crate::errors::new_err(
                    crate::errors::Kind::InvalidFeatures,
                    format!(
                        "invalid features {features:?} for state space with sizes {:?}: \
                         values must be >= 0",
                        self.inner.sizes()
                    ),
                )
            } else {
                crate::errors::core_err(e)
            }
        })
    }

    /// The feature tuple of a state index.
    ///
    /// Raises StateOutOfRangeError if `state` is negative or not below `n_states`.
    fn features<'py>(&self, py: Python<'py>, state: i64) -> PyResult<Bound<'py, PyTuple>> {
        let s = state_index(state, self.inner.n_states())?;
        PyTuple::new(py, self.inner.features(s).py()?)
    }

    fn __len__(&self) -> usize {
        self.inner.n_states()
    }

    fn __repr__(&self) -> String {
        format!("StateSpace({:?})", self.inner.sizes())
    }
}
