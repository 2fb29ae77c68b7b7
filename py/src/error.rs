//! The one error bridge: every error of the core crates and every bad argument becomes
//! `invdyn.InvdynError` (a `ValueError`) carrying the core's message; a file that does
//! not exist (a robot, a saved model) is `invdyn.InvdynFileNotFoundError`, a
//! `FileNotFoundError` that is also an `InvdynError`.

use std::path::Path;
use std::sync::{Mutex, MutexGuard};

use invdyn_dynamics::DynamicsError;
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

/// `invdyn.InvdynFileNotFoundError`, made once: a `FileNotFoundError` that is also an
/// `InvdynError` (bases in that order, so that `errno`, `strerror` and `filename` are
/// set as for any `FileNotFoundError`).
pub(crate) fn file_not_found_type(py: Python<'_>) -> PyResult<&Bound<'_, PyType>> {
    static TYPE: PyOnceLock<Py<PyType>> = PyOnceLock::new();
    let ty = TYPE.get_or_try_init(py, || -> PyResult<Py<PyType>> {
        let bases = PyTuple::new(
            py,
            [
                py.get_type::<PyFileNotFoundError>(),
                py.get_type::<InvdynError>(),
            ],
        )?;
        let dict = PyDict::new(py);
        dict.set_item("__module__", "invdyn")?;
        dict.set_item(
            "__doc__",
            "A file that does not exist (a robot, a saved model): a FileNotFoundError \
             (filename is the path) and an InvdynError.",
        )?;
        let made = py
            .get_type::<PyType>()
            .call1(("InvdynFileNotFoundError", bases, dict))?;
        Ok(made.cast_into::<PyType>()?.unbind())
    })?;
    Ok(ty.bind(py))
}

/// A core error as a Python exception: `InvdynFileNotFoundError` (errno `ENOENT`,
/// `filename` the path) for a file that does not exist, `InvdynError` for the rest.
pub(crate) fn dynamics_error(py: Python<'_>, e: DynamicsError) -> PyErr {
    if let DynamicsError::FileNotFound { path } = &e {
        match file_not_found_type(py) {
            Ok(ty) => {
                const ENOENT: i32 = 2;
                return PyErr::from_type(
                    ty.clone(),
                    (ENOENT, "No such file or directory", path.clone()),
                );
            }
            Err(made) => return made,
        }
    }
    raise(e.to_string())
}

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

/// The text of the file at `path` (`what` names it in messages): a missing file raises
/// `invdyn.InvdynFileNotFoundError` naming the path, any other failure `InvdynError`.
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
