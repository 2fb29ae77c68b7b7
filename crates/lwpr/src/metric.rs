//! Distance-metric learning: stochastic gradient descent on the penalised leave-one-out
//! cost (3.9) with respect to the upper-triangular factor `M` of `D = M^T M` (3.8), with
//! the reference's transient multiplier, step guard and optional meta learning of the
//! rates by incremental delta-bar-delta (`docs/algorithms.md`, "LWPR").

use crate::kernel::Activation;
use crate::linalg::gram_upper;
use crate::params::Params;
use crate::pls::RegressionOut;
use crate::pool::Pool;
use crate::workspace::Workspace;

/// Updates `M`, `D`, the learning rates and the gradient memory traces of RF `k` after
/// its regression update. `ws.s` must hold the new projections (left there by
/// [`update_regression`](crate::pls::update_regression)). Returns whether the step guard
/// halved a learning rate.
pub(crate) fn update_metric(
    pool: &mut Pool,
    k: usize,
    xn: &[f64],
    act: Activation,
    reg: RegressionOut,
    params: &Params,
    ws: &mut Workspace,
) -> bool {
    let n = pool.n;
    let r = pool.n_reg[k];
    let so = k * pool.rc;
    let mo = k * pool.ml;
    let nf = n as f64;

    // Projections with enough data to enter the derivative.
    let lam0 = pool.lambda[so];
    for j in 0..r {
        ws.ok[j] = pool.n_data[so + j] * (1.0 - lam0) > 0.1;
    }
    if !ws.ok[0] {
        return false;
    }
    let w = act.w;
    let (e, e_cv) = (reg.e, reg.e_cv);
    let (e2, e_cv2) = (e * e, e_cv * e_cv);

    let mut h = 0.0;
    for j in 0..r {
        if ws.ok[j] {
            h += ws.s[j] * ws.s[j] / pool.ss_s2[so + j];
        }
    }
    h *= w;
    let big_w = pool.sum_w[so];
    let big_e = if r == 1 {
        pool.sum_e_cv2[so]
    } else if pool.n_data[so + r - 1] > 2.0 * nf {
        pool.sum_e_cv2[so + r - 1]
    } else {
        pool.sum_e_cv2[so + r - 2]
    };
    // transient multiplier: damps the gradient while the RF is young
    let tm = {
        let t = pool.sum_e2[k] / (big_e + 1e-10);
        let t2 = t * t;
        (t2 * t2).min(1.0)
    };

    // dJ1/dw of the leave-one-out term of (3.9), with the memory traces H and r
    let mut dj1dw = -big_e / big_w + e_cv2;
    for j in 0..r {
        if ws.ok[j] {
            let ps = ws.s[j] / pool.ss_s2[so + j];
            ws.ps[j] = ps;
            ws.pse[j] = e * ps;
            dj1dw -= 2.0 * ws.pse[j] * pool.h_tr[so + j] + 2.0 * ps * ps * pool.r_tr[so + j];
        } else {
            ws.ps[j] = 0.0;
            ws.pse[j] = 0.0;
        }
    }
    dj1dw /= big_w;
    let ww = w / big_w;

    for i in 0..n {
        ws.dx[i] = xn[i] - pool.c[k * n + i];
    }
    // penalty (gamma / n) sum D_ij^2 enters with a factor 2 twice
    let pen2 = 2.0 * params.penalty;
    let (dwdq, dd) = (act.dwdq, act.ddwdqdq);
    let meta = params.meta;

    if params.diag_only {
        for j in 0..n {
            let mj = pool.m[mo + j];
            let aux = 2.0 * mj;
            let dqdm = ws.dx[j] * ws.dx[j] * aux;
            ws.dwdm[j] = dqdm * dwdq;
            ws.dj2dm[j] = pen2 * pool.d[mo + j] * aux;
            if meta {
                ws.ddwdmdm[j] = dd * dqdm * dqdm + 2.0 * dwdq * ws.dx[j] * ws.dx[j];
                ws.ddj2dmdm[j] = pen2 * (2.0 * pool.d[mo + j] + aux * aux);
            }
        }
    } else {
        // (M dx)_r and the squared row norms of M (upper triangular)
        for row in 0..n {
            let mrow = &pool.m[mo + row * n..mo + (row + 1) * n];
            let mut t = 0.0;
            let mut t2 = 0.0;
            for i in row..n {
                t += mrow[i] * ws.dx[i];
                t2 += mrow[i] * mrow[i];
            }
            ws.mdx[row] = t;
            ws.mrow2[row] = t2;
        }
        for row in 0..n {
            for col in row..n {
                let idx = row * n + col;
                // dq/dM_rc = 2 dx_c (M dx)_r
                let dqdm = 2.0 * ws.dx[col] * ws.mdx[row];
                // sum_{i>=r} D_ic M_ri
                let mut sum_aux = 0.0;
                for i in row..n {
                    sum_aux += pool.d[mo + i * n + col] * pool.m[mo + row * n + i];
                }
                ws.dwdm[idx] = dqdm * dwdq;
                ws.dj2dm[idx] = 2.0 * pen2 * sum_aux;
                if meta {
                    let mrc = pool.m[mo + idx];
                    ws.ddwdmdm[idx] = dd * dqdm * dqdm + 2.0 * dwdq * ws.dx[col] * ws.dx[col];
                    ws.ddj2dmdm[idx] =
                        2.0 * pen2 * (pool.d[mo + col * n + col] + ws.mrow2[row] + mrc * mrc);
                }
            }
        }
    }

    // Second derivative of J1 with respect to w (meta learning only).
    let ddj1dwdw = if meta {
        let mut s_pse = 0.0;
        for j in 0..r {
            s_pse += ws.s[j] * ws.pse[j];
        }
        let mut v = 2.0 * (e2 * h / w - e_cv2 / big_w) + big_e / (big_w * big_w);
        for j in 0..r {
            v += 4.0 * (ws.pse[j] / big_w + ws.ps[j] * s_pse) * pool.h_tr[so + j];
        }
        v / big_w
    } else {
        0.0
    };

    // dJ/dM = (w/W) dJ2/dM + dw/dM dJ1/dw (stored in dj2dm), with meta learning of alpha
    let mut max_m: f64 = 0.0;
    let mut reduced = false;
    let each = |idx: usize, pool: &mut Pool, ws: &mut Workspace| {
        let djdm = ww * ws.dj2dm[idx] + ws.dwdm[idx] * dj1dw;
        ws.dj2dm[idx] = djdm;
        if meta {
            let ddjdmdm = ww * ws.ddj2dmdm[idx]
                + ws.ddwdmdm[idx] * dj1dw
                + ws.dwdm[idx] * ws.dwdm[idx] * ddj1dwdw;
            let g = mo + idx;
            let aux = (params.meta_rate * tm * djdm * pool.meta_h[g]).clamp(-0.1, 0.1);
            let b = (pool.meta_b[g] - aux).clamp(-10.0, 10.0);
            pool.meta_b[g] = b;
            let alpha = b.exp();
            pool.alpha[g] = alpha;
            let decay = (1.0 - alpha * ddjdmdm * tm).max(0.0);
            pool.meta_h[g] = pool.meta_h[g] * decay - alpha * tm * djdm;
        }
    };
    if params.diag_only {
        for j in 0..n {
            max_m = max_m.max(pool.m[mo + j].abs());
            each(j, pool, ws);
        }
    } else {
        for row in 0..n {
            for col in row..n {
                let idx = row * n + col;
                max_m = max_m.max(pool.m[mo + idx].abs());
                each(idx, pool, ws);
            }
        }
    }

    // Step with the guard: an element whose step exceeds 0.1 max|M| is not moved and
    // its rate is halved (3.8).
    let mut step = |idx: usize, pool: &mut Pool| {
        let g = mo + idx;
        let delta = pool.alpha[g] * tm * ws.dj2dm[idx];
        if delta > 0.1 * max_m {
            pool.alpha[g] *= 0.5;
            reduced = true;
        } else {
            pool.m[g] -= delta;
        }
    };
    if params.diag_only {
        for j in 0..n {
            step(j, pool);
        }
        for j in 0..n {
            let mj = pool.m[mo + j];
            pool.d[mo + j] = mj * mj;
        }
    } else {
        for row in 0..n {
            for col in row..n {
                step(row * n + col, pool);
            }
        }
        let (m, d) = (&pool.m[mo..mo + pool.ml], &mut pool.d[mo..mo + pool.ml]);
        gram_upper(m, d, n);
    }

    // Memory traces of the gradient, as the reference updates them, also for h > 1: a
    // sample revisited (later passes over the same data) has a leverage h above 1 in
    // young RFs, and the reference's negative 1 / (1 - h) there is part of its
    // behaviour (skipping h >= 1, as this crate did before, made multi-pass training
    // diverge from the reference at the first such sample and end markedly worse).
    // Only the pole h = 1 itself is skipped, which keeps |1 / (1 - h)| <= 1e10.
    let one_minus_h = 1.0 - h;
    if one_minus_h.abs() > 1e-10 {
        for j in 0..r {
            if ws.ok[j] {
                let sj = ws.s[j];
                let lam = pool.lambda[so + j];
                pool.h_tr[so + j] = lam * pool.h_tr[so + j] + (w / one_minus_h) * sj * e_cv * tm;
                pool.r_tr[so + j] =
                    lam * pool.r_tr[so + j] + (w * w * e_cv2 / one_minus_h) * sj * sj * tm;
            }
        }
    }
    reduced
}
