//! Monte Carlo sweeps (`invdyn.sweep`): a checked sweep definition ([`PySweepPlan`]) whose
//! samples run in Rust with the GIL released, on this machine's pool ([`PySweepPlan::run`],
//! with the `--out` outputs and resume of `invdyn sweep`) or a chunk at a time
//! ([`PySweepPlan::run_samples`], what one Ray task calls). `invdyn._sweep` turns the
//! columns into a pandas DataFrame.
//!
//! Columns come back as `{name: column}` in the order of `sweep::run::row_schema`:
//! integer columns (`sample`, `seed`) as int64 arrays, text columns (`controller`,
//! `status`) as lists of `str`, every value and metric column as a float64 array in which
//! NaN stands for the core's null (a metric of a failed run; `rows.parquet` holds null
//! there, and `status` says why the run failed).

use std::path::PathBuf;
use std::sync::Arc;

use numpy::IntoPyArray;
use numpy::ndarray::Array1;
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyDict, PyList, PyTuple};

use invdyn::experiments::sweep::run::{SweepOptions, definition, rows_table, run};
use invdyn::experiments::sweep::sample_run::METRICS;
use invdyn::experiments::sweep::table::{ColumnData, ResultTable};
use invdyn::experiments::sweep::{SWEEPS, SweepPlan};

use crate::error::{OrRaise, raise, type_error};
use crate::progress::{Reporter, progress_option};

/// `{name: description}` of every shipped sweep (`experiments/sweeps/*.toml`).
#[pyfunction]
pub fn sweeps(py: Python<'_>) -> PyResult<Bound<'_, PyDict>> {
    let d = PyDict::new(py);
    for s in SWEEPS {
        d.set_item(s.name, s.description)?;
    }
    Ok(d)
}

/// The definition of a shipped sweep (by name) or of a sweep file (by path), as
/// `(toml_text, base_dir)`: `base_dir` is the folder a relative `base` path is read from
/// (the file's folder; `None` for a shipped sweep).
#[pyfunction]
pub fn sweep_definition(source: &str) -> PyResult<(String, Option<String>)> {
    let (text, dir) = definition(source).or_raise()?;
    Ok((text, dir.map(|d| d.display().to_string())))
}

/// TOML text of a sweep definition given as JSON (what `json.dumps(dict)` makes of a
/// dict spec). JSON has no datetimes and TOML no null: a `null` anywhere is refused.
#[pyfunction]
pub fn sweep_toml_from_json(json: &str) -> PyResult<String> {
    let value: serde_json::Value = serde_json::from_str(json)
        .map_err(|e| raise(format!("the sweep definition is not valid JSON: {e}")))?;
    if !value.is_object() {
        return Err(raise("a sweep definition must be a dict (a TOML table)"));
    }
    let value = toml_value(&value, "")?;
    toml::to_string(&value).map_err(|e| {
        raise(format!(
            "the sweep definition cannot be written as TOML: {e}"
        ))
    })
}

/// `v` as a TOML value; `at` is its key path, for messages.
fn toml_value(v: &serde_json::Value, at: &str) -> PyResult<toml::Value> {
    use serde_json::Value as J;
    let key = |k: &str| {
        if at.is_empty() {
            k.to_string()
        } else {
            format!("{at}.{k}")
        }
    };
    Ok(match v {
        J::Null => {
            return Err(raise(format!(
                "`{}` is None: a sweep definition has no null values (leave the key out)",
                if at.is_empty() { "the definition" } else { at }
            )));
        }
        J::Bool(b) => toml::Value::Boolean(*b),
        J::Number(n) => match (n.as_i64(), n.as_f64()) {
            (Some(i), _) => toml::Value::Integer(i),
            (None, Some(f)) if n.is_f64() => toml::Value::Float(f),
            _ => return Err(raise(format!("`{at}`: {n} does not fit a TOML integer"))),
        },
        J::String(s) => toml::Value::String(s.clone()),
        J::Array(items) => toml::Value::Array(
            items
                .iter()
                .enumerate()
                .map(|(i, x)| toml_value(x, &format!("{at}[{i}]")))
                .collect::<PyResult<_>>()?,
        ),
        J::Object(m) => {
            let mut t = toml::Table::new();
            for (k, x) in m {
                t.insert(k.clone(), toml_value(x, &key(k))?);
            }
            toml::Value::Table(t)
        }
    })
}

/// The columns of `table` as `{name: column}` (see the module doc).
fn columns<'py>(py: Python<'py>, table: &ResultTable) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    for c in table.columns() {
        match &c.data {
            ColumnData::Int(v) => {
                d.set_item(&c.name, Array1::from(v.clone()).into_pyarray(py))?;
            }
            ColumnData::Float(v) => {
                let a: Array1<f64> = v.iter().map(|x| x.unwrap_or(f64::NAN)).collect();
                d.set_item(&c.name, a.into_pyarray(py))?;
            }
            ColumnData::Text(v) => {
                d.set_item(&c.name, PyList::new(py, v)?)?;
            }
        }
    }
    Ok(d)
}

/// A checked sweep definition, ready to run (`invdyn._invdyn.sweep_prepare`). Immutable;
/// one plan may run from several threads at once.
#[pyclass(frozen, name = "SweepPlan", module = "invdyn._invdyn")]
pub struct PySweepPlan {
    plan: Arc<SweepPlan>,
    base_dir: Option<PathBuf>,
}

/// Parses and checks the sweep definition `spec` (TOML text) as `invdyn sweep` does,
/// before any sample runs; `base_dir` is the folder a relative `base` path is read from;
/// `quick` selects the base's `--quick` durations and the sweep's `quick_samples`.
#[pyfunction]
#[pyo3(signature = (spec, base_dir=None, quick=false))]
pub fn sweep_prepare(
    py: Python<'_>,
    spec: &str,
    base_dir: Option<PathBuf>,
    quick: bool,
) -> PyResult<PySweepPlan> {
    let text = spec.to_string();
    let dir = base_dir.clone();
    let plan = py
        .detach(move || SweepPlan::prepare(&text, dir.as_deref(), quick))
        .or_raise()?;
    Ok(PySweepPlan {
        plan: Arc::new(plan),
        base_dir,
    })
}

/// Worker threads: a non-negative integer (0: every core).
fn workers(obj: &Bound<'_, PyAny>) -> PyResult<usize> {
    if obj.is_instance_of::<PyBool>() {
        return Err(type_error(
            "`workers` must be a non-negative integer, got a bool",
        ));
    }
    obj.extract::<usize>().map_err(|_| {
        type_error(format!(
            "`workers` must be a non-negative integer (0: every core), got {}",
            obj.repr().map(|r| r.to_string()).unwrap_or_default()
        ))
    })
}

#[pymethods]
impl PySweepPlan {
    /// The sweep's `name`.
    #[getter]
    fn name(&self) -> &str {
        &self.plan.sweep.file.name
    }

    /// The sweep's `description`.
    #[getter]
    fn description(&self) -> &str {
        &self.plan.sweep.file.description
    }

    /// The base experiment (its name, or the path it was read from).
    #[getter]
    fn base(&self) -> String {
        self.plan.base.origin.to_string()
    }

    /// The TOML text of the definition.
    #[getter]
    fn text(&self) -> &str {
        &self.plan.text
    }

    /// The folder a relative `base` path is read from (`None`: the working directory).
    #[getter]
    fn base_dir(&self) -> Option<String> {
        self.base_dir.as_ref().map(|d| d.display().to_string())
    }

    /// Whether the base runs with its `--quick` durations.
    #[getter]
    fn quick(&self) -> bool {
        self.plan.quick
    }

    /// Number of samples (each runs every controller).
    #[getter]
    fn n_samples(&self) -> usize {
        self.plan.samples.len()
    }

    /// The controllers compared, in the rows' order.
    #[getter]
    fn controllers(&self) -> Vec<String> {
        self.plan.sweep.file.controllers.clone()
    }

    /// The axes as `(name, [value columns])` (a per-joint axis has one column per joint).
    #[getter]
    fn axes(&self) -> Vec<(String, Vec<String>)> {
        self.plan
            .sweep
            .axes
            .iter()
            .map(|a| (a.name.clone(), a.columns()))
            .collect()
    }

    /// Whether an axis is a grid (its values are the grid's, so a plot bins by value).
    #[getter]
    fn grid_axes(&self) -> Vec<String> {
        use invdyn::experiments::sweep::definition::Distribution;
        self.plan
            .sweep
            .axes
            .iter()
            .filter(|a| matches!(a.distribution, Distribution::Grid(_)))
            .map(|a| a.name.clone())
            .collect()
    }

    /// The value columns, axis by axis.
    #[getter]
    fn value_columns(&self) -> Vec<String> {
        self.plan.columns()
    }

    /// Every column of the rows, in order, with its type (`int`, `float`, `text`).
    #[getter]
    fn columns(&self) -> Vec<(String, &'static str)> {
        invdyn::experiments::sweep::run::row_schema(&self.plan)
            .into_iter()
            .map(|(n, t)| (n, t.as_str()))
            .collect()
    }

    /// The metric columns as `{name: meaning}`.
    #[getter]
    fn metrics<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        for (m, meaning) in METRICS {
            d.set_item(m, meaning)?;
        }
        Ok(d)
    }

    /// Runs the samples `indices` (in any order; each at most once is not required) on a
    /// pool of `workers` threads (0: every core) with the GIL released, and returns their
    /// rows as `{column: values}` in sample and controller order. The rows depend only
    /// on the definition, `quick` and the sample's index: any split of the samples gives
    /// the rows of the whole sweep.
    #[pyo3(signature = (indices, workers=None))]
    fn run_samples<'py>(
        &self,
        py: Python<'py>,
        indices: Vec<usize>,
        workers: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let workers = workers.map(self::workers).transpose()?.unwrap_or(0);
        let plan = Arc::clone(&self.plan);
        let table = py
            .detach(move || {
                let (rows, _curves) = plan.run_samples(&indices, workers, &|_, _| {})?;
                rows_table(&plan, &rows)
            })
            .or_raise()?;
        columns(py, &table)
    }

    /// Runs the whole sweep on this machine's pool, as `invdyn sweep` does, with the GIL
    /// released: with `out`, the folder of `rows.parquet`, the journals and the summary
    /// (a second run into it resumes; `fresh` starts over), `csv` also writes
    /// `rows.csv`. `progress`: `None`/`False`, `True` (a bar on stderr) or
    /// `f(done, total, message)` in samples. Returns `{"rows": {column: values},
    /// "curves": {column: values}, "markdown": str, "ran": int, "failed": int}` (`ran`:
    /// the samples run now; the others came from the journal in `out`).
    #[pyo3(signature = (workers=None, out=None, csv=false, fresh=false, progress=None))]
    fn run<'py>(
        &self,
        py: Python<'py>,
        workers: Option<&Bound<'py, PyAny>>,
        out: Option<PathBuf>,
        csv: bool,
        fresh: bool,
        progress: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let workers = workers.map(self::workers).transpose()?.unwrap_or(0);
        let (bar, reporter) = match progress {
            Some(p) => progress_option(p)?,
            None => (false, None),
        };
        let opts = SweepOptions {
            quick: self.plan.quick,
            workers,
            out,
            csv,
            fresh,
            progress: bar,
            on_progress: reporter.as_ref().map(Reporter::hook),
        };
        let plan = Arc::clone(&self.plan);
        let outcome = py.detach(move || run(&plan, &opts));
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
        d.set_item("rows", columns(py, &outcome.rows)?)?;
        d.set_item("curves", columns(py, &outcome.curves)?)?;
        d.set_item("markdown", outcome.markdown)?;
        d.set_item("ran", outcome.ran)?;
        d.set_item("failed", outcome.failed)?;
        Ok(d)
    }

    /// Pickled as its definition: unpickling (e.g. in a Ray worker) checks it again.
    fn __reduce__<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyTuple>> {
        let f = py.import("invdyn._invdyn")?.getattr("sweep_prepare")?;
        let args = (
            self.plan.text.clone(),
            self.base_dir.as_ref().map(|d| d.display().to_string()),
            self.plan.quick,
        );
        PyTuple::new(py, [f.into_any(), args.into_pyobject(py)?.into_any()])
    }

    fn __repr__(&self) -> String {
        format!(
            "<SweepPlan {:?}: base {}, {} samples x {} controllers{}>",
            self.plan.sweep.file.name,
            self.plan.base.origin,
            self.plan.samples.len(),
            self.plan.sweep.file.controllers.len(),
            if self.plan.quick { ", quick" } else { "" }
        )
    }
}
