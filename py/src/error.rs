//! The one error bridge: every error of the core crates and every bad argument becomes
//! `invdyn.InvdynError` (a `ValueError`) carrying the core's message; a missing file
//! `invdyn.FileNotFoundError`, also a builtin `FileNotFoundError`.

use std::path::Path;
use std::sync::{Mutex, MutexGuard};

use pyo3::exceptions::{PyFileNotFoundError, PyValueError};
use pyo3::prelude::*;
use pyo3::sync::PyOnceLock;
use pyo3::types::{PyDict, PyTuple, PyType};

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

/// `invdyn.FileNotFoundError`: a missing file, both a builtin `FileNotFoundError`
/// (`errno`, `filename` set) and an `InvdynError`. Created once per interpreter.
pub(crate) fn file_not_found_type(py: Python<'_>) -> PyResult<&Bound<'_, PyType>> {
    static TYPE: PyOnceLock<Py<PyType>> = PyOnceLock::new();
    let t = TYPE.get_or_try_init(py, || -> PyResult<Py<PyType>> {
        let bases = PyTuple::new(
            py,
            [
                py.get_type::<PyFileNotFoundError>().into_any(),
                py.get_type::<InvdynError>().into_any(),
            ],
        )?;
        let ns = PyDict::new(py);
        ns.set_item("__module__", "invdyn")?;
        ns.set_item(
            "__doc__",
            "A file that does not exist: a FileNotFoundError (errno, filename) and an \
             InvdynError.",
        )?;
        let t = py
            .get_type::<PyType>()
            .call1(("FileNotFoundError", bases, ns))?;
        Ok(t.cast_into::<PyType>()?.unbind())
    })?;
    Ok(t.bind(py))
}

/// The text of the file at `path` (`what` names it in messages): a missing file raises
/// `invdyn.FileNotFoundError` naming the path, any other failure `InvdynError`.
pub(crate) fn read_text(py: Python<'_>, what: &str, path: &Path) -> PyResult<String> {
    match std::fs::read_to_string(path) {
        Ok(text) => Ok(text),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
            let t = file_not_found_type(py)?;
            let msg = format!("no {what} file at {}", path.display());
            Err(PyErr::from_value(t.call1((
                2,
                msg,
                path.display().to_string(),
            ))?))
        }
        Err(e) => Err(raise(format!(
            "cannot read the {what} file {}: {e}",
            path.display()
        ))),
    }
}
