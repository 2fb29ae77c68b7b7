//! Prior knowledge (thesis 5.2, Algorithm 4): a function `tau(x)` (for instance the
//! rigid-body model or only its gravity term) whose first-order expansion initialises
//! every receptive field created where the model knows nothing yet.
//!
//! A prior supplies its value and, optionally, its Jacobian `d tau / d x`. Without one
//! the slope is found by perturbation (5.2). Note that (5.2) as printed,
//! `(tau(x - tol e_k) - tau(x)) / tol`, is the *negative* slope; this crate uses the
//! backward difference `(tau(x) - tau(x - tol e_k)) / tol` that the text means.

use crate::workspace::Workspace;

/// Prior knowledge of the map `R^n_in -> R^n_out`, in the model's original units.
///
/// Any `Fn(&[f64], &mut [f64]) + Send + Sync` closure is a prior without analytic slope.
/// Implementations should not allocate if `update` and `query` are to stay
/// allocation-free.
pub trait Prior: Send + Sync {
    /// Writes `tau(x)` into `y` (`y.len() == n_out`).
    fn value(&self, x: &[f64], y: &mut [f64]);

    /// Writes the Jacobian `d tau_i / d x_k` row-major into `jac` (`n_out x n_in`) and
    /// returns true, or returns false (the default) to have it found by perturbation.
    fn slope(&self, x: &[f64], jac: &mut [f64]) -> bool {
        let _ = (x, jac);
        false
    }
}

impl<F> Prior for F
where
    F: Fn(&[f64], &mut [f64]) + Send + Sync,
{
    fn value(&self, x: &[f64], y: &mut [f64]) {
        self(x, y)
    }
}

/// Evaluates the prior's value and slope at `x` into `ws.prior_y` and `ws.prior_jac`
/// (once per sample). Returns false if either is not finite.
pub(crate) fn evaluate(prior: &dyn Prior, x: &[f64], tol: f64, ws: &mut Workspace) -> bool {
    if !ws.prior_ready {
        let n = x.len();
        prior.value(x, &mut ws.prior_y);
        if !prior.slope(x, &mut ws.prior_jac) {
            // (5.2), as a backward difference
            ws.prior_x.copy_from_slice(x);
            for k in 0..n {
                ws.prior_x[k] = x[k] - tol;
                prior.value(&ws.prior_x, &mut ws.prior_y2);
                for (i, (y, y2)) in ws.prior_y.iter().zip(&ws.prior_y2).enumerate() {
                    ws.prior_jac[i * n + k] = (y - y2) / tol;
                }
                ws.prior_x[k] = x[k];
            }
        }
        ws.prior_ready = true;
    }
    ws.prior_y.iter().all(|v| v.is_finite()) && ws.prior_jac.iter().all(|v| v.is_finite())
}
