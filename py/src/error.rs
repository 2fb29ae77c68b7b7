//! The one error bridge: every error of the core crates and every bad argument becomes
//! an `invdyn.InvdynError` carrying a message in the user's terms (the argument, what
//! was given, what is allowed; never a Rust or serde type name):
//!
//! * `invdyn.InvdynValueError` (a `ValueError`): a bad value (wrong shape or length, NaN,
//!   out of range, an unknown name or parameter, an invalid model or file, failed IK);
//! * `invdyn.InvdynTypeError` (a `TypeError`): an argument of the wrong type (a `str`
//!   where numbers are expected, ...);
//! * `invdyn.InvdynFileNotFoundError` (a `FileNotFoundError`): a file that does not exist
//!   (a robot, a saved model, a log).
//!
//! The three are subclasses of the builtin first and of `InvdynError(Exception)` second,
//! so that `except ValueError`, `except TypeError`, `except FileNotFoundError` and
//! `except invdyn.InvdynError` all catch what a Python user expects.

use std::path::Path;
use std::sync::{Mutex, MutexGuard};

use invdyn_dynamics::DynamicsError;
use pyo3::exceptions::{PyException, PyFileNotFoundError, PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::sync::PyOnceLock;
use pyo3::types::{PyDict, PyTuple, PyType};

pyo3::create_exception!(
    invdyn,
    InvdynError,
    PyException,
    "The base of every error invdyn raises: InvdynValueError (a ValueError: bad values, \
     shapes, parameters, models or files, failed inverse kinematics), InvdynTypeError (a \
     TypeError: an argument of the wrong type) and InvdynFileNotFoundError (a \
     FileNotFoundError: a file that does not exist)."
);

/// One of the made exception types.
#[derive(Clone, Copy)]
enum Kind {
    Value,
    Type,
    FileNotFound,
}

/// The exception type of `kind`, made once: `class <name>(<builtin>, InvdynError)` in
/// module `invdyn` (the builtin first, so that e.g. `errno`, `strerror` and `filename` are
/// set as for any `FileNotFoundError`).
fn made_type(py: Python<'_>, kind: Kind) -> PyResult<&Bound<'_, PyType>> {
    static VALUE: PyOnceLock<Py<PyType>> = PyOnceLock::new();
    static TYPE: PyOnceLock<Py<PyType>> = PyOnceLock::new();
    static FILE: PyOnceLock<Py<PyType>> = PyOnceLock::new();
    let (cell, name, builtin, doc) = match kind {
        Kind::Value => (
            &VALUE,
            "InvdynValueError",
            py.get_type::<PyValueError>(),
            "A bad value (wrong shape or length, NaN or infinite values, out of range, an \
             unknown name or parameter, an invalid model or file, failed inverse \
             kinematics): a ValueError and an InvdynError.",
        ),
        Kind::Type => (
            &TYPE,
            "InvdynTypeError",
            py.get_type::<PyTypeError>(),
            "An argument of the wrong type (the message names the argument, what was \
             given and what is allowed): a TypeError and an InvdynError.",
        ),
        Kind::FileNotFound => (
            &FILE,
            "InvdynFileNotFoundError",
            py.get_type::<PyFileNotFoundError>(),
            "A file that does not exist (a robot, a saved model, a log): a \
             FileNotFoundError (filename is the path) and an InvdynError.",
        ),
    };
    let ty = cell.get_or_try_init(py, || -> PyResult<Py<PyType>> {
        let bases = PyTuple::new(py, [builtin, py.get_type::<InvdynError>()])?;
        let dict = PyDict::new(py);
        dict.set_item("__module__", "invdyn")?;
        dict.set_item("__doc__", doc)?;
        let made = py.get_type::<PyType>().call1((name, bases, dict))?;
        Ok(made.cast_into::<PyType>()?.unbind())
    })?;
    Ok(ty.bind(py))
}

/// `invdyn.InvdynValueError`.
pub(crate) fn value_error_type(py: Python<'_>) -> PyResult<&Bound<'_, PyType>> {
    made_type(py, Kind::Value)
}

/// `invdyn.InvdynTypeError`.
pub(crate) fn type_error_type(py: Python<'_>) -> PyResult<&Bound<'_, PyType>> {
    made_type(py, Kind::Type)
}

/// `invdyn.InvdynFileNotFoundError`.
pub(crate) fn file_not_found_type(py: Python<'_>) -> PyResult<&Bound<'_, PyType>> {
    made_type(py, Kind::FileNotFound)
}

/// An exception of `kind` with `msg` (the thread holds the GIL wherever errors are made;
/// `attach` then only borrows it).
fn make(kind: Kind, msg: String) -> PyErr {
    Python::attach(|py| match made_type(py, kind) {
        Ok(ty) => PyErr::from_type(ty.clone(), msg),
        Err(e) => e,
    })
}

/// An `InvdynValueError` with `msg`: a bad value.
pub(crate) fn raise(msg: impl Into<String>) -> PyErr {
    make(Kind::Value, msg.into())
}

/// An `InvdynTypeError` with `msg`: an argument of the wrong type.
pub(crate) fn type_error(msg: impl Into<String>) -> PyErr {
    make(Kind::Type, msg.into())
}

/// An `InvdynFileNotFoundError` (errno `ENOENT`, `filename` the path) with `msg`.
pub(crate) fn file_not_found(py: Python<'_>, msg: String, path: String) -> PyErr {
    const ENOENT: i32 = 2;
    match file_not_found_type(py) {
        Ok(ty) => PyErr::from_type(ty.clone(), (ENOENT, msg, path)),
        Err(e) => e,
    }
}

/// A core error as a Python exception: `InvdynFileNotFoundError` for a file that does
/// not exist, `InvdynValueError` for the rest.
pub(crate) fn dynamics_error(py: Python<'_>, e: DynamicsError) -> PyErr {
    if let DynamicsError::FileNotFound { path } = &e {
        return file_not_found(py, "No such file or directory".into(), path.clone());
    }
    raise(e.to_string())
}

/// Converts any core result into a Python result (`InvdynValueError` with the message).
pub(crate) trait OrRaise<T> {
    /// The value, or the error as an `InvdynValueError`.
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
/// `invdyn.InvdynFileNotFoundError` naming the path, any other failure
/// `InvdynValueError`.
pub(crate) fn read_text(py: Python<'_>, what: &str, path: &Path) -> PyResult<String> {
    match std::fs::read_to_string(path) {
        Ok(text) => Ok(text),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Err(file_not_found(
            py,
            format!("no {what} file at {}", path.display()),
            path.display().to_string(),
        )),
        Err(e) => Err(raise(format!(
            "cannot read the {what} file {}: {e}",
            path.display()
        ))),
    }
}
