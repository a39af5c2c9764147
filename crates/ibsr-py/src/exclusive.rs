//! One call at a time per object: the state of an `Agent`, `Task` or `VecTask` sits behind a
//! mutex that a call only ever *tries* to take (docs/design.md §9).
//!
//! Their methods release the GIL while they simulate or train, so a second thread (or a
//! callback of the first call) can call into the same object meanwhile. pyo3's own borrow
//! flag would then raise a plain `RuntimeError` ("Already borrowed"), or panic where the code
//! borrowed by hand; a blocking lock could deadlock against the GIL. A failed `try_lock`
//! is instead an `ibsr.BusyError` (an `IbsrError` that is also a `RuntimeError`), raised
//! before anything is changed.

use std::sync::{Mutex, MutexGuard, TryLockError};

use pyo3::prelude::*;

use crate::errors::{Kind, new_err};

/// The state behind `mutex`, or `BusyError` naming `what` (`"this Task"`) if another call
/// holds it. Every call that changes the state runs its Rust part inside
/// [`crate::errors::detach_guarded`], which catches a panic before it unwinds through the
/// guard, so the mutex is never poisoned by a bug; if it is anyway, the state it protects is
/// not trusted and the call is an `IbsrError`.
pub fn lock<'a, T>(mutex: &'a Mutex<T>, what: &str) -> PyResult<MutexGuard<'a, T>> {
    match mutex.try_lock() {
        Ok(guard) => Ok(guard),
        Err(TryLockError::WouldBlock) => Err(new_err(
            Kind::Busy,
            format!(
                "{what} is in use by another call (another thread, or a callback of a call \
                 on it): one call at a time"
            ),
        )),
        Err(TryLockError::Poisoned(_)) => Err(new_err(
            Kind::Ibsr,
            format!(
                "internal error in ibsr (please report it): an earlier call on {what} panicked"
            ),
        )),
    }
}
