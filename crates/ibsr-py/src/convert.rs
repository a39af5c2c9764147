//! Conversions between Python values and the plain Rust values core and sim take.

use pyo3::prelude::*;

use crate::errors::{Kind, new_err};

/// A state index from Python: negative values are out of range, not an `OverflowError`.
pub fn state_index(state: i64, n_states: usize) -> PyResult<usize> {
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

/// A non-negative count or size (`name` says which, for the message).
pub fn count(name: &str, value: i64) -> PyResult<usize> {
    usize::try_from(value).map_err(|_| {
        new_err(
            Kind::InvalidParameter,
            format!("invalid parameter `{name}` = {value}: must be >= 0"),
        )
    })
}
