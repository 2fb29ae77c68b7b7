//! `invdyn.experiments()` and `invdyn.run(...)`: the thesis' experiments of the umbrella
//! crate (`invdyn::experiments`), run with the GIL released; the result's table, JSON
//! summary and signals (numpy arrays) go back to Python, where `invdyn._run` wraps them.
//! A run's progress goes to stderr as a bar or to a Python callable (see [`Reporter`]).

use std::path::PathBuf;

use numpy::IntoPyArray;
use numpy::ndarray::{Array1, Array2};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyString};
use serde_json::Value;

use invdyn::experiments::{EXPERIMENTS, RunOptions};

use crate::convert::{from_json, integer, to_py, type_name};
use crate::error::{OrRaise, raise, type_error};
use crate::progress::{Reporter, progress_option};

/// `{name: description}` of every shipped experiment, in the order `invdyn list` shows.
#[pyfunction]
pub fn experiments(py: Python<'_>) -> PyResult<Bound<'_, PyDict>> {
    let d = PyDict::new(py);
    for e in EXPERIMENTS {
        d.set_item(e.name, e.description)?;
    }
    Ok(d)
}

/// A non-negative integer argument (`bool`, float and `str` are refused with
/// `InvdynTypeError`, a negative integer with `InvdynValueError`).
fn count(what: &str, obj: &Bound<'_, PyAny>) -> PyResult<u64> {
    let v = integer(what, obj, "a non-negative integer")?;
    u64::try_from(v).map_err(|_| raise(format!("`{what}` must be a non-negative integer, got {v}")))
}

/// `None` or a path (`str` or `os.PathLike`).
fn path(what: &str, obj: &Bound<'_, PyAny>) -> PyResult<Option<PathBuf>> {
    if obj.is_none() {
        return Ok(None);
    }
    crate::convert::path(what, obj, "None or a path (str or os.PathLike)").map(Some)
}

/// One signal of the summary as a numpy array: an array of numbers becomes `(N,)`, an
/// array of equally long arrays `(N, k)`; `null` becomes NaN.
fn signal<'py>(py: Python<'py>, name: &str, v: &Value) -> PyResult<Bound<'py, PyAny>> {
    let bad = |why: &str| raise(format!("signal `{name}`: {why}"));
    let number = |x: &Value| match x {
        Value::Null => Some(f64::NAN),
        Value::Number(n) => n.as_f64(),
        _ => None,
    };
    let Value::Array(items) = v else {
        return Err(bad("not an array"));
    };
    if let Some(Value::Array(first)) = items.first() {
        let width = first.len();
        let mut data = Vec::with_capacity(items.len() * width);
        for (i, row) in items.iter().enumerate() {
            let Value::Array(row) = row else {
                return Err(bad(&format!("row {i} is not an array")));
            };
            if row.len() != width {
                return Err(bad(&format!(
                    "row {i} has {} values, row 0 has {width}",
                    row.len()
                )));
            }
            for x in row {
                data.push(number(x).ok_or_else(|| bad(&format!("row {i}: not a number")))?);
            }
        }
        let a =
            Array2::from_shape_vec((items.len(), width), data).map_err(|e| bad(&e.to_string()))?;
        return Ok(a.into_pyarray(py).into_any());
    }
    let data = items
        .iter()
        .map(number)
        .collect::<Option<Vec<f64>>>()
        .ok_or_else(|| bad("holds a value that is not a number"))?;
    Ok(Array1::from(data).into_pyarray(py).into_any())
}

/// The summary's `signals` (and any under `timing.signals`) as `{name: array}`.
fn signals<'py>(py: Python<'py>, summary: &Value) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    for group in [&summary["signals"], &summary["timing"]["signals"]] {
        if let Value::Object(m) = group {
            for (name, v) in m {
                d.set_item(name, signal(py, name, v)?)?;
            }
        }
    }
    Ok(d)
}

/// Runs a shipped experiment (`invdyn run NAME`) with the GIL released and returns
/// `{"table": {caption, columns, rows}, "summary": dict, "signals": {name: array},
/// "log_path": str | None}`. Every argument is checked here: a wrong type raises
/// `InvdynTypeError`, a bad value `InvdynValueError`, like the core's own errors.
///
/// `progress`: `True` shows the core's bar on stderr; a callable `f(done, total,
/// message)` is called as the run advances (see [`Reporter`]): if it raises, the run
/// still completes and its first exception is raised here instead of returning (if the
/// run failed too, the run's `InvdynError` is raised with that exception as its cause).
/// Runs over `seeds > 1` report no progress.
#[pyfunction]
#[pyo3(signature = (name, quick, seed, config, out, seeds, progress=None))]
// The Python signature of `invdyn.run`, one argument each.
#[allow(clippy::too_many_arguments)]
pub fn run_experiment<'py>(
    py: Python<'py>,
    name: &Bound<'py, PyAny>,
    quick: &Bound<'py, PyAny>,
    seed: &Bound<'py, PyAny>,
    config: &Bound<'py, PyAny>,
    out: &Bound<'py, PyAny>,
    seeds: &Bound<'py, PyAny>,
    progress: Option<&Bound<'py, PyAny>>,
) -> PyResult<Bound<'py, PyDict>> {
    let name = name
        .cast::<PyString>()
        .map_err(|_| {
            type_error(format!(
                "`name` must be an experiment name (str), got {}",
                type_name(name)
            ))
        })?
        .to_string();
    let quick = crate::convert::flag("quick", quick)?;
    let seed = count("seed", seed)?;
    let seeds = count("seeds", seeds)?;
    if seeds == 0 {
        return Err(raise("`seeds` must be at least 1"));
    }
    let (bar, reporter) = match progress {
        Some(p) => progress_option(p)?,
        None => (false, None),
    };
    let opts = RunOptions {
        quick,
        seed,
        out: path("out", out)?,
        config: path("config", config)?,
        progress: bar,
        seeds: usize::try_from(seeds)
            .map_err(|_| raise(format!("`seeds` {seeds} is too large")))?,
        // The runs over several seeds have no progress display (the core's `over_seeds`
        // turns the bar off); the callback is left out likewise.
        on_progress: reporter.as_ref().filter(|_| seeds == 1).map(Reporter::hook),
    };
    let outcome = py.detach(move || invdyn::experiments::run(&name, &opts));
    let callback_error = reporter.and_then(|r| r.take_error());
    let outcome = match (outcome.or_raise(), callback_error) {
        (Ok(o), None) => o,
        (Ok(_), Some(e)) => return Err(e),
        (Err(e), cause) => {
            e.set_cause(py, cause);
            return Err(e);
        }
    };
    let d = PyDict::new(py);
    d.set_item("table", to_py(py, &outcome.table)?)?;
    d.set_item("summary", from_json(py, &outcome.summary)?)?;
    d.set_item("signals", signals(py, &outcome.summary)?)?;
    d.set_item(
        "log_path",
        outcome.log_path.map(|p| p.display().to_string()),
    )?;
    Ok(d)
}
