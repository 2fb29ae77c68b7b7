//! One training sample for one output dimension: activation of every receptive field,
//! the local updates of those activated above 0.001, and the bookkeeping of the two
//! most active RFs that decides creation and pruning (`docs/algorithms.md`, "LWPR").

use crate::journal::Journal;
use crate::linalg::{diag_quadratic, full_quadratic};
use crate::metric::update_metric;
use crate::params::Params;
use crate::pls::{AddOutcome, check_add_projection, forget, update_regression};
use crate::pool::Pool;
use crate::stats::OutputStats;
use crate::workspace::Workspace;

/// RFs are updated only when activated above this (the reference's constant).
pub(crate) const UPDATE_CUTOFF: f64 = 0.001;

/// Squared distance `q` of the raw input `x` (scaled by `inv_norm_in`) from RF `k`:
/// O(n) with a diagonal metric, O(n^2 / 2) with a full one.
#[inline(always)]
pub(crate) fn distance(pool: &Pool, params: &Params, k: usize, x: &[f64]) -> f64 {
    let c = &pool.c[pool.vr(k)];
    let m = pool.mr(k);
    if params.diag_only {
        diag_quadratic(x, &params.inv_norm_in, c, &pool.d[m])
    } else {
        full_quadratic(x, &params.inv_norm_in, c, &pool.m[m])
    }
}

/// The two largest activations of a pass and their RFs (and the squared distance of
/// the second, beyond which an RF cannot enter: activations fall with `q`).
#[derive(Clone, Copy, Debug)]
pub(crate) struct TopTwo {
    pub w_max: f64,
    pub i_max: Option<usize>,
    q_max: f64,
    pub w_sec: f64,
    pub i_sec: Option<usize>,
    q_sec: f64,
}

impl Default for TopTwo {
    fn default() -> Self {
        TopTwo {
            w_max: 0.0,
            i_max: None,
            q_max: f64::INFINITY,
            w_sec: 0.0,
            i_sec: None,
            q_sec: f64::INFINITY,
        }
    }
}

impl TopTwo {
    /// Offers RF `k` with activation `w` at squared distance `q`.
    #[inline]
    pub fn push(&mut self, w: f64, q: f64, k: usize) {
        if w > self.w_sec {
            if w > self.w_max {
                self.w_sec = self.w_max;
                self.i_sec = self.i_max;
                self.q_sec = self.q_max;
                self.w_max = w;
                self.i_max = Some(k);
                self.q_max = q;
            } else {
                self.w_sec = w;
                self.i_sec = Some(k);
                self.q_sec = q;
            }
        }
    }

    /// Whether an RF at squared distance `q` could enter (`w(q) > w_sec`).
    #[inline]
    pub fn could_enter(&self, q: f64) -> bool {
        q < self.q_sec
    }
}

/// Result of training one output on one sample.
#[derive(Clone, Copy, Debug)]
pub(crate) struct TrainOut {
    /// Weighted mean of the trusted RFs' predictions after their update (normalised).
    pub yp: f64,
    pub top: TopTwo,
}

/// Updates every RF of `pool` activated above 0.001 by the sample (`x` raw, `xn`
/// normalised, `yn` normalised output), saving each into `journal` before it changes.
/// Stops at the first RF whose update leaves a non-finite number and returns the name of
/// that quantity (the caller rolls the journal back), likewise for a non-finite
/// prediction.
#[allow(clippy::too_many_arguments)]
pub(crate) fn train_output(
    pool: &mut Pool,
    params: &Params,
    ws: &mut Workspace,
    journal: &mut Journal,
    x: &[f64],
    xn: &[f64],
    yn: f64,
    stats: &mut OutputStats,
) -> Result<TrainOut, &'static str> {
    let mut top = TopTwo::default();
    let mut yp = 0.0;
    let mut sum_w = 0.0;
    // beyond q_upd no RF is updated; the kernel is evaluated only where it matters
    let q_upd = params.kernel.q_limit(UPDATE_CUTOFF);
    for k in 0..pool.len {
        let q = distance(pool, params, k, x);
        if q >= q_upd && !top.could_enter(q) {
            continue;
        }
        let act = params.kernel.eval(q);
        let w = act.w;
        top.push(w, q, k);
        if w > UPDATE_CUTOFF {
            journal.save_training(pool, k, params.meta);
            let reg = update_regression(pool, k, xn, yn, w, ws);
            if pool.trusted[k] {
                yp += w * reg.yp;
                sum_w += w;
            }
            if params.update_d && update_metric(pool, k, xn, act, reg, params, ws) {
                stats.rate_reductions += 1;
            }
            match check_add_projection(pool, k, params, journal) {
                AddOutcome::Added => stats.projections_added += 1,
                AddOutcome::Refused => stats.projections_refused += 1,
                AddOutcome::Nothing => {}
            }
            forget(pool, k, params);
            pool.refresh_derived(k);
            if !pool.trained_finite(k, params.meta) {
                return Err(pool.non_finite_field(k).unwrap_or("prediction"));
            }
        }
    }
    let yp = if sum_w > 0.0 { yp / sum_w } else { 0.0 };
    if !yp.is_finite() {
        return Err("prediction");
    }
    Ok(TrainOut { yp, top })
}
