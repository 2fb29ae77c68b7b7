//! The progress of a run or sweep for Python: a bar on stderr, or a Python callable
//! called from the core's threads (the one bridge of `invdyn.run` and `invdyn.sweep`).

use std::sync::{Arc, Mutex};

use invdyn::experiments::{ProgressEvent, ProgressHook};
use pyo3::prelude::*;
use pyo3::types::PyBool;

use crate::convert::type_name;
use crate::error::{lock, type_error};

/// A Python callable `f(done, total, message)` receiving a run's progress, and the
/// first exception it raised.
///
/// The run calls it from its own threads with the GIL released; each call re-acquires
/// the GIL. Once it has raised, it is not called again; the run goes on to its end and
/// the binding then raises that exception (`invdyn.run`, `invdyn.sweep`).
pub(crate) struct Reporter {
    callback: Py<PyAny>,
    error: Mutex<Option<PyErr>>,
}

impl Reporter {
    /// The first exception the callback raised, if any (taken: asked once, after the run).
    pub(crate) fn take_error(&self) -> Option<PyErr> {
        lock(&self.error).take()
    }

    /// The hook of `RunOptions::on_progress` that calls the callback.
    pub(crate) fn hook(self: &Arc<Self>) -> ProgressHook {
        let me = Arc::clone(self);
        Arc::new(move |e: &ProgressEvent<'_>| {
            // The lock is taken before the GIL, and no lock is taken while holding the
            // GIL, so that a callback releasing the GIL cannot deadlock another thread.
            let mut error = lock(&me.error);
            if error.is_some() {
                return;
            }
            Python::attach(|py| {
                if let Err(err) = me.callback.call1(py, (e.done, e.total, e.message)) {
                    *error = Some(err);
                }
            });
        })
    }
}

/// `progress`: `None` or `False` (nothing), `True` (a bar on stderr) or a callable.
pub(crate) fn progress_option(obj: &Bound<'_, PyAny>) -> PyResult<(bool, Option<Arc<Reporter>>)> {
    if obj.is_none() {
        return Ok((false, None));
    }
    if let Ok(b) = obj.cast::<PyBool>() {
        return Ok((b.is_true(), None));
    }
    if obj.is_callable() {
        return Ok((
            false,
            Some(Arc::new(Reporter {
                callback: obj.clone().unbind(),
                error: Mutex::new(None),
            })),
        ));
    }
    Err(type_error(format!(
        "`progress` must be None, a bool or a callable f(done, total, message), got {}",
        type_name(obj)
    )))
}
