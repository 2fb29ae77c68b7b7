//! # invdyn-lwpr
//!
//! Locally Weighted Projection Regression (Vijayakumar, D'Souza and Schaal 2005), as the
//! reference library LWPR 1.2.x implements it and as thesis section 3.2.1 uses it, with
//! the prior-knowledge initialisation of thesis section 5.2 (Algorithm 4).
//!
//! A model maps `R^n_in -> R^n_out` with one independent set of receptive fields (RFs) per
//! output. Each RF is a Gaussian (or bisquare) window `w = exp(-(x-c)^T D (x-c) / 2)`
//! (3.6) around its centre with a local linear model (3.5) fitted by incremental partial
//! least squares; predictions are the `w`-weighted mean of the local models (3.7). The
//! distance metric `D = M^T M` is learned by stochastic gradient descent (3.8) on the
//! penalised leave-one-out cost (3.9); RFs are created where no RF is activated above
//! `w_gen` and pruned where two overlap above `w_prune`. Inputs and outputs are
//! normalised by `norm_in` / `norm_out` first. Defaults are the reference's
//! ([`LwprConfig::default`]).
//!
//! Real-time shape: capacity is fixed at construction (`max_rfs` per output,
//! `max_projections` per RF) with all storage preallocated; [`Lwpr::update`],
//! [`Lwpr::query`] and the `predict*` methods allocate nothing, and predictions take
//! `&self`. A full pool follows [`PoolFullPolicy`] and is counted in [`OutputStats`].
//! With a diagonal metric (the default) an activation costs O(n_in).
//!
//! Hardened entry points: every size is checked against the documented limits of
//! [`limits`] before anything is allocated; [`Lwpr::update`] and [`Lwpr::query`] are
//! transactional (a sample that is non-finite, too large, or that would make any model
//! quantity non-finite is refused with an error and the model is unchanged, rolled back
//! from preallocated storage if need be); an optional outlier gate (`outlier_gate`, off
//! by default) refuses and counts samples far from the prediction; predictions are
//! never silently non-finite; loading validates every length and invariant and names
//! the field, and saving refuses a model holding a non-finite number.
//!
//! Prior knowledge ([`Prior`], any closure `Fn(&[f64], &mut [f64])`, optionally with an
//! analytic slope): RFs created where the model knows nothing start from the prior's
//! first-order expansion, and [`Lwpr::query`] creates them at query points.
//!
//! ```
//! use invdyn_lwpr::{Lwpr, LwprConfig};
//!
//! let mut config = LwprConfig::default();
//! config.init_d = invdyn_lwpr::MatrixSpec::Scalar(100.0); // narrower RFs than the default 25
//! let mut model = Lwpr::new(config, 1, 1)?;
//! let f = |x: f64| (3.0 * x).sin();
//! for i in 0..3000 {
//!     let x = ((i * 7919) % 1000) as f64 / 1000.0 * 2.0 - 1.0; // deterministic scan
//!     model.update(&[x], &[f(x)])?;
//! }
//! let mut y = [0.0];
//! model.predict(&[0.3], &mut y)?;
//! assert!((y[0] - f(0.3)).abs() < 0.05, "{}", y[0]);
//! assert!(model.predict(&[f64::NAN], &mut y).is_err()); // bad input is an error
//!
//! // save and load: the copy predicts identically
//! let copy = Lwpr::from_json(&model.to_json()?)?;
//! let mut y2 = [0.0];
//! copy.predict(&[0.3], &mut y2)?;
//! assert_eq!(y, y2);
//!
//! // a prior: with no data, a query creates an RF holding the prior's expansion
//! let mut fresh = Lwpr::new(LwprConfig::default(), 1, 1)?
//!     .with_prior(|x: &[f64], y: &mut [f64]| y[0] = 2.0 * x[0] + 1.0);
//! fresh.query(&[0.5], &mut y)?;
//! assert!((y[0] - 2.0).abs() < 1e-6);
//! # Ok::<(), invdyn_lwpr::LwprError>(())
//! ```
#![forbid(unsafe_code)]
#![warn(missing_docs)]
// Index loops follow the notation of the algorithm (input i, projection j, RF k) over
// several parallel arrays and read more clearly than zipped iterators.
#![allow(clippy::needless_range_loop)]

pub mod config;
pub mod error;
mod journal;
mod kernel;
pub mod limits;
mod linalg;
mod metric;
mod model;
mod params;
pub mod persist;
mod pls;
mod pool;
mod predict;
pub mod prior;
pub mod stats;
mod structure;
mod train;
mod view;
mod workspace;

pub use config::{Kernel, LwprConfig, MatrixSpec, NormKeyword, NormSpec, PoolFullPolicy};
pub use error::{LwprError, Result};
pub use limits::{
    MAX_INPUTS, MAX_MAGNITUDE, MAX_MODEL_BYTES, MAX_NORM, MAX_OUTPUTS, MAX_RFS, MIN_NORM,
};
pub use model::Lwpr;
pub use prior::Prior;
pub use stats::{LwprStats, OutputStats};
pub use view::ReceptiveField;
