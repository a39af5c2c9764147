//! `ibsr.StateSpace`: factored discrete state spaces.

use numpy::PyArray1;
use pyo3::prelude::*;
use pyo3::types::PyTuple;

use crate::convert::{Int, count, f64_array, int_sequence, state_index, vector_to_numpy};
use crate::errors::IntoPyResult;
use crate::errors::{Kind, new_err};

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

impl From<&ibsr_core::StateSpace> for PyStateSpace {
    fn from(space: &ibsr_core::StateSpace) -> Self {
        Self {
            inner: space.clone(),
        }
    }
}

#[pymethods]
impl PyStateSpace {
    #[new]
    #[pyo3(signature = (sizes))]
    fn new(sizes: &Bound<'_, PyAny>) -> PyResult<Self> {
        let sizes = int_sequence("sizes", sizes)?
            .into_iter()
            .map(|k| count("sizes", &Int::Value(k)))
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
    fn index(&self, features: &Bound<'_, PyAny>) -> PyResult<usize> {
        let features = int_sequence("features", features)?;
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

    /// The feature tuple of the state ``index``.
    ///
    /// Raises StateOutOfRangeError if ``index`` is negative or not below ``n_states``.
    fn features<'py>(&self, py: Python<'py>, index: Int) -> PyResult<Bound<'py, PyTuple>> {
        let s = state_index(&index, self.inner.n_states())?;
        PyTuple::new(py, self.inner.features(s).py()?)
    }

    /// The QBIASSR bias vector of ``state`` for the Q table ``q`` of shape
    /// (n_states, n_actions): for each input variable x_i, the mean of Q(ss, .) over the k_i
    /// states ss that agree with ``state`` on every other input (``state`` itself and
    /// unvisited states included), averaged over the n inputs (docs/design.md §3.3).
    ///
    /// Raises ShapeMismatchError if ``q`` does not have n_states rows and at least one column,
    /// StateOutOfRangeError for a bad ``state``.
    fn bias<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        state: Int,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let (table, shape) = f64_array("q", q)?;
        let n_states = self.inner.n_states();
        if shape.len() != 2 || shape[0] != n_states || shape[1] == 0 {
            return Err(new_err(
                Kind::ShapeMismatch,
                format!(
                    "shape mismatch for `q`: expected ({n_states}, n_actions) with \
                     n_actions >= 1, got {shape:?}"
                ),
            ));
        }
        let s = state_index(&state, n_states)?;
        let mut out = vec![0.0; shape[1]];
        ibsr_core::select::q_bias(&self.inner, &table, shape[1], s, &mut out).py()?;
        Ok(vector_to_numpy(py, &out))
    }

    fn __len__(&self) -> usize {
        self.inner.n_states()
    }

    fn __repr__(&self) -> String {
        format!("StateSpace({:?})", self.inner.sizes())
    }
}
