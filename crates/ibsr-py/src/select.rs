//! Action-selection functions: the Boltzmann distribution.

use numpy::PyArray1;
use pyo3::prelude::*;

use crate::convert::{Float, f64_vector, vector_to_numpy};
use crate::errors::IntoPyResult;

/// The Boltzmann (softmax) distribution over scores ``z`` at ``temperature`` T:
/// ``p_a ∝ exp((z_a - max z) / T)``, as a new float64 array.
///
/// T = 0 is the greedy limit: the maximal scores share the probability equally. Never NaN,
/// never overflows, whatever the scores (down to T = 1e-300). Raises InvalidParameterError
/// for a negative, NaN or infinite temperature or a non-finite score.
#[pyfunction]
pub fn boltzmann<'py>(
    py: Python<'py>,
    z: &Bound<'py, PyAny>,
    temperature: Float,
) -> PyResult<Bound<'py, PyArray1<f64>>> {
    let z = f64_vector("z", z)?;
    let temperature = temperature.get("temperature")?;
    let mut out = vec![0.0; z.len()];
    ibsr_core::select::boltzmann(&z, temperature, &mut out)
        .map_err(|mut e| {
            // Core calls the vector `scores`; name the argument as the caller spelled it.
            if let ibsr_core::Error::InvalidParameter { name, .. }
            | ibsr_core::Error::ShapeMismatch { name, .. } = &mut e
                && *name == "scores"
            {
                *name = "z";
            }
            e
        })
        .py()?;
    Ok(vector_to_numpy(py, &out))
}
