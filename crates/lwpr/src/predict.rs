//! Predictions of one output dimension from its receptive fields (3.7), with the
//! reference's confidence bound and the Jacobian of the prediction. Read-only and free
//! of scratch buffers, so that `predict` takes `&self`.

use crate::linalg::affine_dot;
use crate::params::Params;
use crate::pool::Pool;
use crate::train::distance;

/// Mean prediction (normalised units), the sum of the weights that entered it and the
/// largest activation of any RF.
#[derive(Clone, Copy, Debug, Default)]
pub(crate) struct Mean {
    pub y: f64,
    pub sum_w: f64,
    pub w_max: f64,
}

/// `y = sum_k w_k y_k / sum_k w_k` over trusted RFs with `w_k > cutoff` (3.7), each local
/// model `y_k = beta0 + b_k^T (x - mean_x)` evaluated in O(n) from its cached slope.
pub(crate) fn mean(pool: &Pool, params: &Params, x: &[f64]) -> Mean {
    let mut out = Mean::default();
    let mut sum_wy = 0.0;
    let q_lim = params.kernel.q_limit(params.cutoff);
    let mut q_min = f64::INFINITY;
    for k in 0..pool.len {
        let q = distance(pool, params, k, x);
        q_min = q_min.min(q);
        if q >= q_lim {
            continue;
        }
        let w = params.kernel.weight(q);
        if w > params.cutoff && pool.trusted[k] {
            let vr = pool.vr(k);
            let yk = pool.beta0[k]
                + affine_dot(
                    x,
                    &params.inv_norm_in,
                    &pool.mean_x[vr.clone()],
                    &pool.slope[vr],
                );
            sum_wy += w * yk;
            out.sum_w += w;
        }
    }
    out.w_max = max_weight(params, pool, q_min);
    if out.sum_w > 0.0 {
        out.y = sum_wy / out.sum_w;
    }
    out
}

/// The largest activation is that of the nearest RF (activations fall with `q`).
#[inline]
fn max_weight(params: &Params, pool: &Pool, q_min: f64) -> f64 {
    if pool.len == 0 {
        0.0
    } else {
        params.kernel.weight(q_min)
    }
}

/// Mean prediction and the confidence bound of the reference library: per RF
/// `sigma_k^2 = sum_e_cv2 / (sum_w - SSp) (1 + w sum_j s_j^2 / SSs2_j)`, combined as
/// `sqrt(sum w sigma^2 + sum w y^2 - (sum w y)^2 / sum w) / sum w` (infinite without
/// any trusted RF).
pub(crate) fn mean_conf(pool: &Pool, params: &Params, x: &[f64]) -> (Mean, f64) {
    mean_conf_of(pool, params, x, false)
}

/// How far an RF's error statistics must have come before the outlier gate trusts its
/// confidence bound: `n_data (1 - lambda) > 0.2`, twice the reference's condition for
/// accumulating `sum_e_cv2` at all (`> 0.1`), so that the accumulated errors cover
/// about as much of the RF's weight as the sum they are divided by. (With 0.1, the
/// first few hundred samples of a clean stream saw a few percent refused.)
const GATE_MATURITY: f64 = 0.2;

/// [`mean_conf`] over the trusted RFs whose error statistics are established (see
/// [`GATE_MATURITY`]), or over all trusted RFs; `w_max` is over all RFs either way. The
/// outlier gate uses the former: a young RF's bound holds little or no error estimate.
pub(crate) fn mean_conf_of(pool: &Pool, params: &Params, x: &[f64], mature: bool) -> (Mean, f64) {
    let mut out = Mean::default();
    let (mut sum_wy, mut sum_wyy, mut sum_conf) = (0.0, 0.0, 0.0);
    let inv = &params.inv_norm_in;
    let q_lim = params.kernel.q_limit(params.cutoff);
    let mut q_min = f64::INFINITY;
    for k in 0..pool.len {
        let q = distance(pool, params, k, x);
        q_min = q_min.min(q);
        if q >= q_lim {
            continue;
        }
        let w = params.kernel.weight(q);
        if !(w > params.cutoff && pool.trusted[k]) {
            continue;
        }
        if mature {
            let s0 = pool.si(k, 0);
            if pool.n_data[s0] * (1.0 - pool.lambda[s0]) <= GATE_MATURITY {
                continue;
            }
        }
        let ne = pool.n_eff(k);
        let mean_x = &pool.mean_x[pool.vr(k)];
        let mut yk = pool.beta0[k];
        let mut s2 = 0.0;
        for j in 0..ne {
            let aj = &pool.a[pool.pr(k, j)];
            let s = affine_dot(x, inv, mean_x, aj);
            let si = pool.si(k, j);
            yk += pool.beta[si] * s;
            s2 += s * s / pool.ss_s2[si];
        }
        let last = pool.si(k, ne.max(1) - 1);
        let sigma2 = pool.sum_e_cv2[last] / (pool.sum_w[last] - pool.ssp[k]) * (1.0 + w * s2);
        sum_wy += w * yk;
        sum_wyy += w * yk * yk;
        sum_conf += w * sigma2;
        out.sum_w += w;
    }
    out.w_max = max_weight(params, pool, q_min);
    if out.sum_w > 0.0 {
        out.y = sum_wy / out.sum_w;
        let conf = (sum_conf + sum_wyy - sum_wy * out.y).abs().sqrt() / out.sum_w;
        (out, conf)
    } else {
        (out, f64::INFINITY)
    }
}

/// Mean prediction and its gradient with respect to the normalised input, written into
/// `grad` (length `n_in`): `dy/dx = sum_k [dw_k/dx (y_k - y) + w_k b_k] / sum_k w_k` with
/// `dw/dx = 2 (dw/dq) D (x - c)`. Two passes (the mean first), no scratch.
pub(crate) fn mean_grad(pool: &Pool, params: &Params, x: &[f64], grad: &mut [f64]) -> Mean {
    let m = mean(pool, params, x);
    grad.fill(0.0);
    if m.sum_w <= 0.0 {
        return m;
    }
    let n = pool.n;
    let inv = &params.inv_norm_in;
    let q_lim = params.kernel.q_limit(params.cutoff);
    for k in 0..pool.len {
        let q = distance(pool, params, k, x);
        if q >= q_lim {
            continue;
        }
        let (w, dwdq) = params.kernel.weight_slope(q);
        if !(w > params.cutoff && pool.trusted[k]) {
            continue;
        }
        let vr = pool.vr(k);
        let slope = &pool.slope[vr.clone()];
        let yk = pool.beta0[k] + affine_dot(x, inv, &pool.mean_x[vr.clone()], slope);
        let c = &pool.c[vr];
        let f = 2.0 * dwdq * (yk - m.y);
        let mo = k * pool.ml;
        if params.diag_only {
            for i in 0..n {
                let dx = x[i] * inv[i] - c[i];
                grad[i] += f * pool.d[mo + i] * dx + w * slope[i];
            }
        } else {
            for i in 0..n {
                let row = &pool.d[mo + i * n..mo + (i + 1) * n];
                let mut ddx = 0.0;
                for j in 0..n {
                    ddx += row[j] * (x[j] * inv[j] - c[j]);
                }
                grad[i] += f * ddx + w * slope[i];
            }
        }
    }
    for g in grad.iter_mut() {
        *g /= m.sum_w;
    }
    m
}
