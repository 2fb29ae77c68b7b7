//! # invdyn-sogp
//!
//! Gaussian-process learners of maps `R^D -> R^n` for inverse dynamics inside a control
//! loop (thesis 3.2.3-3.2.6 and 5.3). Knows nothing of robots: the rigid-body model
//! enters as a prior mean function.
//!
//! - [`Sogp`]: the sparse online GP of Csato and Opper (thesis 3.2.5, Algorithm 3):
//!   `M` basis vectors fixed at construction, novelty `gamma`, full and projected
//!   (eta-scaled) updates, deletion of the least informative BV, symmetric updates and
//!   periodic rebuilds of `Q = K_B^{-1}`, one GP per output. `update` is
//!   `O(M^2 + M D)`, prediction `O(M D)` (mean) / `O(M^2)` (variance); neither allocates.
//!   Hyperparameters are learned online ([`Sogp::learn_step`], each step a bounded
//!   amount of work, [`GpConfig::learn_step_flops`]) by NCG on the BV set plus
//!   a bounded window of recent samples, with the sparse model's own likelihood (the
//!   `hyperlearn` module explains why not the exact evidence), and swapped in with a posterior
//!   rebuild when an optimisation finishes, if they are better than those in use on the
//!   current data ([`GpConfig::validate_swap`], [`GpConfig::restart_growth`]).
//! - [`Spgp`]: SPGP / FITC (thesis 3.2.4): pseudo-inputs and hyperparameters learned
//!   jointly by NCG on the FITC likelihood in its stable Cholesky form, noise bounded
//!   below; prediction `O(M D)` / `O(M^2)`; an incremental mode (rank-one posterior
//!   updates plus bounded re-optimisation steps on a buffer of recent samples).
//! - [`Gpr`]: exact GP regression (3.13), the reference for the sparse models.
//!
//! Inside (private modules): the SE-ARD kernel (3.11) in log-hyperparameters
//! ([`Hyperparameters`], [`KernelKind`]; isotropic as a special case); exact, FITC, DTC
//! and VFE negative log likelihoods with gradients (`evidence`, `sparse_evidence`: no
//! `n x n x D` tensors, finite-difference tested); Polak-Ribiere nonlinear conjugate
//! gradients with the secant line search (Algorithm 5, corrected) as a resumable state
//! machine, one evaluation per step or ask / tell for evaluations split over several
//! steps (`ncg`); initial hyperparameters from a batch (`pretrain`, thesis 5.3); one
//! Cholesky module (`cholesky`) for every factor of every learner.
//!
//! The three models are one generic front end, [`MultiOutput`], over a single-output GP
//! per output ([`SparseOnlineGp`], [`FitcGp`], [`ExactGp`]): validation, normalisation,
//! the prior, prediction, the transactional update and persistence are written once.
//!
//! Every model has the same interface: `new(config, n_in, n_out)`, `update(x, y)`,
//! `predict(x, mean_out, var_out)` (latent variance; add `noise_variance(j)` for a new
//! observation), `predict_mean`, `fit(x, y)` on a batch (rows are samples), `stats()`,
//! `save` / `load` / `to_json` / `from_json`, an optional prior mean `m(x)`
//! ([`PriorMean`]; predictions are `m(x*) + k*^T alpha`, thesis 5.3) and
//! `update_with_prior` / `predict_with_prior` for callers that evaluate the prior
//! themselves. Configuration keys ([`GpConfig`]) are the config-file keys of
//! `invdyn fit --config`.
//!
//! Hardening: every size a user gives (`n_in`, `n_out`, `capacity`, `window`, a batch)
//! is checked against the documented limits of [`limits`], including a memory budget,
//! before anything is allocated, and the whole configuration is validated first. `update`
//! is transactional: bad input (wrong lengths, NaN, infinities, also from the prior;
//! values above [`MAX_MAGNITUDE`]), a sample that would make a model quantity
//! non-finite, and (with the optional [`GpConfig::outlier_gate`]) an outlier are a
//! [`GpError`] and leave the model unchanged, bit for bit, without allocating.
//! Predictions that would not be finite are errors. `from_json` / `load` validate every
//! array length and invariant of a saved model and name the field that is wrong;
//! `to_json` / `save` refuse a model that would not load.
//!
//! ```
//! use std::sync::Arc;
//! use invdyn_sogp::{GpConfig, SharedPrior, Sogp};
//!
//! // Learn y = sin(3 x0) + x1 on top of a prior that knows only the linear part.
//! let prior: SharedPrior = Arc::new(|x: &[f64], m: &mut [f64]| m[0] = x[1]);
//! let cfg = GpConfig::from_toml_str("capacity = 20\nwindow = 40\nmax_iterations = 10")?;
//! let mut gp = Sogp::new(cfg, 2, 1)?.with_prior(prior.clone());
//!
//! let (mut mean, mut var) = ([0.0], [0.0]);
//! gp.predict(&[0.3, 2.0], &mut mean, &mut var)?;
//! assert_eq!(mean[0], 2.0); // no data yet: exactly the prior
//!
//! for i in 0..600 {
//!     let x = [((i * 37) % 100) as f64 / 50.0 - 1.0, ((i * 61) % 100) as f64 / 50.0 - 1.0];
//!     gp.update(&x, &[(3.0 * x[0]).sin() + x[1]])?; // O(M^2 + M D), allocation-free
//!     if i % 5 == 0 {
//!         gp.learn_step(); // one bounded NCG step on the BVs and the window
//!     }
//! }
//! gp.predict(&[0.3, 0.5], &mut mean, &mut var)?;
//! assert!((mean[0] - (0.9f64.sin() + 0.5)).abs() < 0.1 && var[0] >= 0.0);
//!
//! // Save, load (re-attach the prior), predict identically.
//! let mut loaded = Sogp::from_json(&gp.to_json()?)?;
//! loaded.set_prior(Some(prior));
//! let (mut m2, mut v2) = ([0.0], [0.0]);
//! loaded.predict(&[0.3, 0.5], &mut m2, &mut v2)?;
//! assert_eq!((mean, var), (m2, v2));
//! # Ok::<(), invdyn_sogp::GpError>(())
//! ```
#![forbid(unsafe_code)]
#![warn(missing_docs)]
#![allow(clippy::needless_range_loop)]

mod cholesky;
pub mod config;
pub mod error;
mod evidence;
mod exact;
mod fitc;
mod frontend;
mod gpr;
mod hyperlearn;
mod init;
mod kernel;
pub mod limits;
mod linalg;
mod multi;
mod ncg;
mod normalise;
mod online;
mod persist;
mod pretrain;
pub mod prior;
mod rebuild;
mod rng;
mod scratch;
mod sogp;
mod sparse_evidence;
mod spgp;
pub mod stats;
mod trust;
#[cfg(test)]
mod unit_tests;
mod window;

pub use config::GpConfig;
pub use error::{GpError, Result};
pub use exact::ExactGp;
pub use fitc::FitcGp;
pub use gpr::{Gpr, GprStats};
pub use hyperlearn::{HyperLearner, LearnObjective, LearnStatus};
pub use kernel::{Hyperparameters, KernelKind};
pub use limits::{
    MAX_CAPACITY, MAX_INPUTS, MAX_MAGNITUDE, MAX_MODEL_BYTES, MAX_OUTPUTS, MAX_STATE, MAX_WINDOW,
};
pub use multi::MultiOutput;
pub use ncg::NcgStatus;
pub use online::{SogpCounters, SogpSettings, SparseOnlineGp, StepKind};
pub use prior::{PriorMean, SharedPrior};
pub use sogp::{Sogp, SogpOutputStats, SogpStats};
pub use spgp::{Spgp, SpgpOutputStats, SpgpStats};
pub use stats::{FitReport, OptimiseReport};

/// Internals re-exported only for this crate's criterion benches
/// (`benches/hyper_step.rs` times one whole evaluation of the sparse objective, which no
/// public method runs by itself). Not part of the API: it may change at any time.
#[doc(hidden)]
pub mod bench_support {
    pub use crate::sparse_evidence::{SparseObjective, SparseWorkspace};
}
