//! The local model of a receptive field: weighted running means, incremental partial
//! least squares with added projections, and the forgetting schedule (thesis 3.2.1;
//! `docs/algorithms.md`, "LWPR").

use crate::journal::Journal;
use crate::linalg::dot;
use crate::params::Params;
use crate::pool::Pool;
use crate::workspace::Workspace;

/// What the regression update reports to the distance-metric update.
#[derive(Clone, Copy, Debug)]
pub(crate) struct RegressionOut {
    /// Prediction of this RF at the sample after the update (normalised units).
    pub yp: f64,
    /// Cross-validation error (before the update) of the last trusted projection stage.
    pub e_cv: f64,
    /// Error after the update.
    pub e: f64,
}

/// Updates means and PLS statistics of RF `k` with the normalised sample `(xn, yn)` of
/// activation `w`. Leaves the new projections `s_j` in `ws.s` and the mean-free input in
/// `ws.z[..n]`.
pub(crate) fn update_regression(
    pool: &mut Pool,
    k: usize,
    xn: &[f64],
    yn: f64,
    w: f64,
    ws: &mut Workspace,
) -> RegressionOut {
    let n = pool.n;
    let r = pool.n_reg[k];
    let vo = k * n;
    let so = k * pool.rc;
    let po = so * n;

    // Step 2: weighted running means with weights lambda_0 sum_w_0 and w.
    let swl = pool.sum_w[so] * pool.lambda[so];
    let inv = 1.0 / (swl + w);
    for i in 0..n {
        let mx = (swl * pool.mean_x[vo + i] + w * xn[i]) * inv;
        pool.mean_x[vo + i] = mx;
        let z = xn[i] - mx;
        ws.z[i] = z;
        pool.var_x[vo + i] = (swl * pool.var_x[vo + i] + w * z * z) * inv;
    }
    let beta0 = (swl * pool.beta0[k] + w * yn) * inv;
    pool.beta0[k] = beta0;
    let ymz = yn - beta0;

    // Step 3: project with the old directions: s_j = u_j^T z_j, z_{j+1} = z_j - p_j s_j.
    for j in 0..r {
        let (zj, rest) = ws.z.split_at_mut((j + 1) * n);
        let zj = &zj[j * n..];
        let sj = dot(&pool.u[po + j * n..po + (j + 1) * n], zj);
        ws.s[j] = sj;
        if j + 1 < r {
            let pj = &pool.p[po + j * n..po + (j + 1) * n];
            for i in 0..n {
                rest[i] = zj[i] - pj[i] * sj;
            }
        }
    }

    // CV errors e_cv_j = r - sum_{l<=j} beta_l s_l (old betas); targets t_0 = r,
    // t_{j+1} = e_cv_j; sum_w_j <- lambda_j sum_w_j + w.
    let mut acc = 0.0;
    for j in 0..r {
        acc += pool.beta[so + j] * ws.s[j];
        ws.e_cv[j] = ymz - acc;
        pool.sum_w[so + j] = pool.sum_w[so + j] * pool.lambda[so + j] + w;
    }
    ws.yt[0] = ymz;
    for j in 1..r {
        ws.yt[j] = ws.e_cv[j - 1];
    }

    let mut ws2 = 0.0;
    for j in 0..r {
        let lam = pool.lambda[so + j];
        let lam_slow = 0.9 + 0.1 * lam;
        let wt = w * ws.yt[j];
        let pj = po + j * n..po + (j + 1) * n;
        let zj = &ws.z[j * n..(j + 1) * n];
        let sxy = &mut pool.sxy[pj.clone()];
        let mut norm2 = 0.0;
        for i in 0..n {
            let v = sxy[i] * lam_slow + wt * zj[i];
            sxy[i] = v;
            norm2 += v * v;
        }
        // u_j = SXY_j / ||SXY_j|| unless numerically zero
        if norm2 > 1e-24 {
            let f = if norm2.is_finite() {
                1.0 / norm2.sqrt()
            } else {
                // the squares overflowed (statistics beyond ~1e154): scale first, so
                // that u_j stays a unit vector (unreachable with ordinary data)
                1.0 / scaled_norm(sxy)
            };
            let u = &mut pool.u[pj.clone()];
            for i in 0..n {
                u[i] = f * sxy[i];
            }
        }
        let sj = ws.s[j];
        let wsj = w * sj;
        let mut ss2 = lam * pool.ss_s2[so + j] + sj * wsj;
        if ss2 < f64::MIN_POSITIVE {
            // a projection that sees no spread any more (repeated identical inputs) would
            // decay to a subnormal or zero variance and an infinite 1 / SSs2; it stops
            // at the smallest normal number instead (unreachable otherwise)
            ss2 = f64::MIN_POSITIVE;
        }
        pool.ss_s2[so + j] = ss2;
        let ssy = lam * pool.ss_y[so + j] + ws.yt[j] * wsj;
        pool.ss_y[so + j] = ssy;
        let inv_s2 = 1.0 / ss2;
        pool.beta[so + j] = ssy * inv_s2;
        let ssx = &mut pool.ssx[pj.clone()];
        let p = &mut pool.p[pj];
        for i in 0..n {
            let v = lam * ssx[i] + wsj * zj[i];
            ssx[i] = v;
            p[i] = inv_s2 * v;
        }
        ws2 += wsj * wsj * inv_s2;
    }
    pool.ssp[k] = pool.lambda[so + r - 1] * pool.ssp[k] + ws2;

    // Re-project the mean-free input with the new directions.
    ws.xu.copy_from_slice(&ws.z[..n]);
    for j in 0..r {
        let pj = po + j * n..po + (j + 1) * n;
        let sj = dot(&pool.u[pj.clone()], &ws.xu);
        ws.s[j] = sj;
        if j + 1 < r {
            let p = &pool.p[pj];
            for i in 0..n {
                ws.xu[i] -= sj * p[i];
            }
        }
    }

    // The last projection enters the prediction only after 2 n_in samples.
    let last_ok = pool.n_data[so + r - 1] > 2.0 * n as f64;
    let r_eff = if last_ok { r } else { r - 1 };
    let mut ypred = 0.0;
    for j in 0..r_eff {
        ypred += pool.beta[so + j] * ws.s[j];
    }
    let e_cv = if r_eff > 0 { ws.e_cv[r_eff - 1] } else { ymz };
    let e = ymz - ypred;

    if pool.n_data[so] * (1.0 - pool.lambda[so]) > 0.1 {
        pool.sum_e2[k] = pool.sum_e2[k] * pool.lambda[so + r - 1] + w * e * e;
        for j in 0..r {
            let ec = ws.e_cv[j];
            pool.sum_e_cv2[so + j] = pool.sum_e_cv2[so + j] * pool.lambda[so + j] + w * ec * ec;
        }
    }
    if pool.n_data[so] > 2.0 * n as f64 {
        pool.trusted[k] = true;
    }
    RegressionOut {
        yp: ypred + beta0,
        e_cv,
        e,
    }
}

/// `||v||` without overflow or underflow of the squares: `m sqrt(sum (v_i / m)^2)` with
/// `m = max |v_i|` (0 for a zero vector).
pub(crate) fn scaled_norm(v: &[f64]) -> f64 {
    let m = v.iter().fold(0.0f64, |a, x| a.max(x.abs()));
    if m == 0.0 || !m.is_finite() {
        return m;
    }
    m * v.iter().map(|x| (x / m) * (x / m)).sum::<f64>().sqrt()
}

/// Outcome of the projection-adding test.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum AddOutcome {
    /// The criterion does not ask for a projection.
    Nothing,
    /// A projection was added.
    Added,
    /// The criterion asked for one, but the RF already has `max_projections`.
    Refused,
}

/// Step 5: add a PLS direction when the last one reduced the CV error enough and has
/// seen (almost) as much data as the first.
pub(crate) fn check_add_projection(
    pool: &mut Pool,
    k: usize,
    params: &Params,
    journal: &mut Journal,
) -> AddOutcome {
    let n = pool.n;
    let r = pool.n_reg[k];
    if r >= n || r < 2 {
        return AddOutcome::Nothing;
    }
    let so = k * pool.rc;
    let mse_r = pool.sum_e_cv2[so + r - 1] / pool.sum_w[so + r - 1] + 1e-10;
    let mse_r1 = pool.sum_e_cv2[so + r - 2] / pool.sum_w[so + r - 2] + 1e-10;
    let nd = pool.n_data[so + r - 1];
    let wanted = mse_r < params.add_threshold * mse_r1
        && nd > 0.99 * pool.n_data[so]
        && nd * (1.0 - pool.lambda[so + r - 1]) > 0.5;
    if !wanted {
        return AddOutcome::Nothing;
    }
    if r >= pool.rc {
        return AddOutcome::Refused;
    }
    journal.save_projection(pool, k, r);
    init_projection(pool, k, r, params);
    pool.n_reg[k] = r + 1;
    pool.ssp[k] = 0.0;
    AddOutcome::Added
}

/// Resets projection `j` of RF `k` to the reference's initial state: direction and
/// loading the unit vector `e_j`, `SSs2 = init_S2`, `sum_w = 1e-10`, `lambda =
/// init_lambda`, all other statistics zero (`n_data` is set by the caller).
pub(crate) fn init_projection(pool: &mut Pool, k: usize, j: usize, params: &Params) {
    let n = pool.n;
    let o = (k * pool.rc + j) * n;
    for v in [&mut pool.u, &mut pool.p, &mut pool.sxy, &mut pool.ssx] {
        v[o..o + n].fill(0.0);
    }
    pool.u[o + j] = 1.0;
    pool.p[o + j] = 1.0;
    let s = k * pool.rc + j;
    pool.ss_s2[s] = params.init_s2;
    pool.ss_y[s] = 0.0;
    pool.beta[s] = 0.0;
    pool.sum_w[s] = 1e-10;
    pool.n_data[s] = 0.0;
    pool.lambda[s] = params.init_lambda;
    pool.sum_e_cv2[s] = 0.0;
    pool.h_tr[s] = 0.0;
    pool.r_tr[s] = 0.0;
}

/// Step 6: `n_data_j <- lambda_j n_data_j + 1`, `lambda_j <- tau lambda_j + final (1 -
/// tau)`.
pub(crate) fn forget(pool: &mut Pool, k: usize, params: &Params) {
    let so = k * pool.rc;
    for j in 0..pool.n_reg[k] {
        let lam = pool.lambda[so + j];
        pool.n_data[so + j] = pool.n_data[so + j] * lam + 1.0;
        pool.lambda[so + j] =
            params.tau_lambda * lam + params.final_lambda * (1.0 - params.tau_lambda);
    }
}
