//! The prior mean function `m(x)` (thesis 5.3): a GP with mean `m` predicts
//! `m(x*) + k*^T alpha`, so that with no data it predicts the prior exactly and far from
//! the data it falls back to the prior instead of to zero.
//!
//! A prior is anything that maps an input (raw units, before `norm_in`) to all outputs
//! (raw units), e.g. the rigid-body model `tau = RNE(q, qd, qdd)` or only the gravity
//! torque. The models call it in `update`, `predict` and `fit`; in a control loop it must
//! not allocate. Priors are not serialised: re-attach one after loading a model
//! (`set_prior`). A caller that computes the prior itself (with its own workspace) can
//! pass the values directly with `update_with_prior` / `predict_with_prior`.

use std::sync::Arc;

/// A prior mean function for all outputs of a model.
pub trait PriorMean: Send + Sync {
    /// Writes `m(x)` (one value per output) into `out`.
    fn mean(&self, x: &[f64], out: &mut [f64]);
}

impl<F: Fn(&[f64], &mut [f64]) + Send + Sync> PriorMean for F {
    fn mean(&self, x: &[f64], out: &mut [f64]) {
        self(x, out)
    }
}

/// A shareable prior.
pub type SharedPrior = Arc<dyn PriorMean>;
