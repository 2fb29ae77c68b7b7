//! Read-only inspection of one receptive field (for tests, plots and diagnostics).
//!
//! Quantities are in the model's normalised units (`x / norm_in`, `y / norm_out`)
//! unless a method says otherwise; per-projection slices have one entry per projection.

use crate::error::{Result, check_vector};
use crate::linalg::affine_dot;
use crate::model::Lwpr;
use crate::pool::Pool;
use crate::train::distance;

/// A borrowed view of receptive field `k` of output `dim`.
#[derive(Clone, Copy)]
pub struct ReceptiveField<'a> {
    model: &'a Lwpr,
    dim: usize,
    k: usize,
}

impl<'a> ReceptiveField<'a> {
    pub(crate) fn new(model: &'a Lwpr, dim: usize, k: usize) -> Self {
        ReceptiveField { model, dim, k }
    }

    fn pool(&self) -> &'a Pool {
        &self.model.pools[self.dim]
    }

    fn dirs(&self, v: &'a [f64]) -> &'a [f64] {
        let p = self.pool();
        let s = p.si(self.k, 0);
        &v[s..s + p.n_reg[self.k]]
    }

    /// Centre `c` (normalised input units).
    pub fn centre(&self) -> &'a [f64] {
        &self.pool().c[self.pool().vr(self.k)]
    }

    /// Distance metric `D`: its diagonal (`n_in` entries) when `diag_only`, else the
    /// full matrix row-major (`n_in^2`).
    pub fn metric(&self) -> &'a [f64] {
        &self.pool().d[self.pool().mr(self.k)]
    }

    /// Upper-triangular factor `M` of `D = M^T M`, in the layout of [`metric`](Self::metric).
    pub fn metric_factor(&self) -> &'a [f64] {
        &self.pool().m[self.pool().mr(self.k)]
    }

    /// Learning rates of the elements of `M`.
    pub fn learning_rates(&self) -> &'a [f64] {
        &self.pool().alpha[self.pool().mr(self.k)]
    }

    /// Number of PLS projections.
    pub fn n_projections(&self) -> usize {
        self.pool().n_reg[self.k]
    }

    /// Weighted mean of the output, the constant of the local model.
    pub fn beta0(&self) -> f64 {
        self.pool().beta0[self.k]
    }

    /// Regression coefficients along the projections.
    pub fn beta(&self) -> &'a [f64] {
        self.dirs(&self.pool().beta)
    }

    /// Slope of the local linear model with respect to the normalised input.
    pub fn slope(&self) -> &'a [f64] {
        &self.pool().slope[self.pool().vr(self.k)]
    }

    /// Weighted mean of the inputs (normalised units).
    pub fn mean_x(&self) -> &'a [f64] {
        &self.pool().mean_x[self.pool().vr(self.k)]
    }

    /// Forgetting-weighted sums of activations, per projection.
    pub fn sum_w(&self) -> &'a [f64] {
        self.dirs(&self.pool().sum_w)
    }

    /// Forgetting-weighted sample counts, per projection.
    pub fn n_data(&self) -> &'a [f64] {
        self.dirs(&self.pool().n_data)
    }

    /// Forgetting factors, per projection.
    pub fn lambda(&self) -> &'a [f64] {
        self.dirs(&self.pool().lambda)
    }

    /// Weighted variances of the projections `SSs2`.
    pub fn ss_s2(&self) -> &'a [f64] {
        self.dirs(&self.pool().ss_s2)
    }

    /// Weighted cross-validation errors per projection stage.
    pub fn sum_e_cv2(&self) -> &'a [f64] {
        self.dirs(&self.pool().sum_e_cv2)
    }

    /// Weighted training error `sum_e2`.
    pub fn sum_e2(&self) -> f64 {
        self.pool().sum_e2[self.k]
    }

    /// Whether the RF has seen enough data (more than `2 n_in` samples) to predict.
    pub fn trustworthy(&self) -> bool {
        self.pool().trusted[self.k]
    }

    /// Activation `w` (3.6) of the raw input `x`.
    pub fn activation(&self, x: &[f64]) -> Result<f64> {
        let p = &self.model.params;
        check_vector("x", x, p.n_in)?;
        Ok(p.kernel.weight(distance(self.pool(), p, self.k, x)))
    }

    /// Prediction of the local linear model (3.5) at the raw input `x`, in output units.
    pub fn local_prediction(&self, x: &[f64]) -> Result<f64> {
        let p = &self.model.params;
        check_vector("x", x, p.n_in)?;
        let vr = self.pool().vr(self.k);
        let yn = self.beta0()
            + affine_dot(
                x,
                &p.inv_norm_in,
                &self.pool().mean_x[vr.clone()],
                &self.pool().slope[vr],
            );
        Ok(yn * p.norm_out[self.dim])
    }
}

impl std::fmt::Debug for ReceptiveField<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ReceptiveField")
            .field("dim", &self.dim)
            .field("index", &self.k)
            .field("centre", &self.centre())
            .field("n_projections", &self.n_projections())
            .field("trustworthy", &self.trustworthy())
            .finish()
    }
}
