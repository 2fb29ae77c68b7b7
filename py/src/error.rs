//! The one error bridge: every error of the core crates and every bad argument becomes
//! `invdyn.InvdynError` (a `ValueError`) carrying the core's message.

use std::sync::{Mutex, MutexGuard};

use pyo3::PyErr;
use pyo3::exceptions::PyValueError;

pyo3::create_exception!(
    invdyn,
    InvdynError,
    PyValueError,
    "Raised for every error of invdyn: bad input (wrong shape or length, NaN or infinite \
     values, unknown parameters), invalid models or files, failed inverse kinematics. \
     A subclass of ValueError; the message is the Rust core's."
);

/// An `InvdynError` with `msg`.
pub(crate) fn raise(msg: impl Into<String>) -> PyErr {
    InvdynError::new_err(msg.into())
}

/// Converts any core result into a Python result (`InvdynError` with the message).
pub(crate) trait OrRaise<T> {
    /// The value, or the error as an `InvdynError`.
    fn or_raise(self) -> pyo3::PyResult<T>;
}

impl<T, E: std::fmt::Display> OrRaise<T> for Result<T, E> {
    fn or_raise(self) -> pyo3::PyResult<T> {
        self.map_err(|e| raise(e.to_string()))
    }
}

/// Locks a mutex, ignoring poisoning (the guarded models validate their inputs before
/// touching state, so a panic cannot leave them half-updated).
pub(crate) fn lock<T>(m: &Mutex<T>) -> MutexGuard<'_, T> {
    m.lock().unwrap_or_else(|e| e.into_inner())
}
