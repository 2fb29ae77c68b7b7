//! # invdyn-py
//!
//! The compiled module `invdyn._invdyn` behind the Python package `invdyn`: a thin layer
//! that converts numpy arrays to the slices of the Rust core and back. No algorithm lives
//! here; every number comes from the core crates.
//!
//! * [`robot::Robot`]: `invdyn_dynamics::Model` (RNE, M, C, G, forward dynamics, FK,
//!   Jacobian, IK, model edits), single samples `(n,)` or batches `(N, n)`.
//! * [`learners`]: `Lwpr`, `Sogp`, `Spgp`, `Gpr`, with a `Robot` as optional prior.
//! * [`log::read_log`]: an MCAP log written by `invdyn_sim::McapLog` as numpy arrays, with
//!   its Metadata records and run segments.
//! * [`experiments`]: the thesis' experiments (`invdyn.experiments()`, `invdyn.run(...)`
//!   through `experiments::run_experiment`), run with the GIL released.
//! * [`sweep`]: Monte Carlo sweeps (`invdyn.sweep(...)`): a checked definition
//!   (`sweep_prepare`) whose samples run with the GIL released, whole or in chunks.
//!
//! Errors ([`error`], the one bridge): every core error and every bad value (wrong
//! shape, NaN, unknown parameter) raises `invdyn.InvdynValueError` (a `ValueError`), an
//! argument of the wrong type `invdyn.InvdynTypeError` (a `TypeError`), a file that does
//! not exist `invdyn.InvdynFileNotFoundError` (a `FileNotFoundError`); all three are
//! subclasses of `invdyn.InvdynError`, and their messages name the argument, what was
//! given and what is allowed. Batch loops run with the GIL released.
#![forbid(unsafe_code)]
#![warn(missing_docs)]

mod convert;
mod error;
pub mod experiments;
pub mod learners;
pub mod log;
mod params;
mod progress;
pub mod robot;
pub mod sweep;

use pyo3::prelude::*;

pub use error::InvdynError;

/// The extension module `invdyn._invdyn`.
#[pymodule]
fn _invdyn(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    m.add("__version__", invdyn::VERSION)?;
    m.add("__git_commit__", invdyn::GIT_COMMIT)?;
    m.add("InvdynError", py.get_type::<InvdynError>())?;
    m.add("InvdynValueError", error::value_error_type(py)?)?;
    m.add("InvdynTypeError", error::type_error_type(py)?)?;
    m.add("InvdynFileNotFoundError", error::file_not_found_type(py)?)?;
    m.add_class::<robot::Robot>()?;
    m.add_class::<learners::PyLwpr>()?;
    m.add_class::<learners::PySogp>()?;
    m.add_class::<learners::PySpgp>()?;
    m.add_class::<learners::PyGpr>()?;
    m.add_class::<learners::LearnStep>()?;
    m.add_function(wrap_pyfunction!(params::config_keys, m)?)?;
    m.add_function(wrap_pyfunction!(log::read_log, m)?)?;
    m.add_function(wrap_pyfunction!(experiments::experiments, m)?)?;
    m.add_function(wrap_pyfunction!(experiments::run_experiment, m)?)?;
    m.add_class::<sweep::PySweepPlan>()?;
    m.add_function(wrap_pyfunction!(sweep::sweeps, m)?)?;
    m.add_function(wrap_pyfunction!(sweep::sweep_definition, m)?)?;
    m.add_function(wrap_pyfunction!(sweep::sweep_toml_from_json, m)?)?;
    m.add_function(wrap_pyfunction!(sweep::sweep_prepare, m)?)?;
    Ok(())
}
