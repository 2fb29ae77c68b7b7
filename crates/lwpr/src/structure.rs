//! Changes to the set of receptive fields: creation at `w_gen` (copying the nearest
//! trusted RF's metric, as the reference does), initialisation from a prior (thesis
//! Algorithm 4), the policy at full capacity, and pruning at `w_prune`.

use crate::config::PoolFullPolicy;
use crate::journal::Journal;
use crate::params::Params;
use crate::pls::init_projection;
use crate::pool::Pool;
use crate::stats::OutputStats;

/// The first-order expansion of a prior at the new centre, in normalised units.
pub(crate) struct PriorInit<'a> {
    /// `tau(c) / norm_out`.
    pub value: f64,
    /// `d tau / d x_k * norm_in_k / norm_out`.
    pub slope: &'a [f64],
}

/// Takes a slot for a new RF: the next free one, or per the pool-full policy the weakest
/// one, or none.
fn take_slot(pool: &mut Pool, params: &Params, stats: &mut OutputStats) -> Option<usize> {
    if pool.len < pool.cap {
        pool.len += 1;
        stats.capacity_reached |= pool.len == pool.cap;
        return Some(pool.len - 1);
    }
    stats.capacity_reached = true;
    match params.pool_full {
        PoolFullPolicy::Skip => {
            stats.refused += 1;
            None
        }
        PoolFullPolicy::ReplaceWeakest => {
            let rc = pool.rc;
            let mut best = 0;
            for k in 1..pool.len {
                if pool.sum_w[k * rc] < pool.sum_w[best * rc] {
                    best = k;
                }
            }
            stats.replaced += 1;
            Some(best)
        }
    }
}

/// Creates an RF centred at `xn`: with the metric, rates, `beta0` and number of
/// projections of `template` if given, else the initial values and `beta0 = yn`; then,
/// with a prior, its linear model set to the prior's expansion. The slot is saved into
/// `journal` before it is written. Returns the slot, or `None` when the pool is full and
/// the policy is `Skip`.
#[allow(clippy::too_many_arguments)]
pub(crate) fn create_rf(
    pool: &mut Pool,
    params: &Params,
    stats: &mut OutputStats,
    journal: &mut Journal,
    template: Option<usize>,
    xn: &[f64],
    yn: f64,
    prior: Option<PriorInit<'_>>,
) -> Option<usize> {
    // read the template before its slot may be overwritten
    let (r, beta0) = match template {
        Some(t) => (pool.n_reg[t], pool.beta0[t]),
        None => (params.init_reg, yn),
    };
    let slot = take_slot(pool, params, stats)?;
    journal.save_full(pool, slot);
    let n = pool.n;
    let mr = pool.mr(slot);
    match template {
        Some(t) => pool.copy_metric(t, slot),
        None => {
            pool.d[mr.clone()].copy_from_slice(&params.init_d);
            pool.m[mr.clone()].copy_from_slice(&params.init_m);
            pool.alpha[mr.clone()].copy_from_slice(&params.init_alpha);
        }
    }
    pool.clear_slot_keep_metric(slot);
    pool.c[slot * n..(slot + 1) * n].copy_from_slice(xn);
    pool.beta0[slot] = beta0;
    pool.n_reg[slot] = r;
    // meta-learning state: b = log(alpha), h = 0 (upper triangle only)
    for (idx, b) in pool.meta_b[mr.clone()].iter_mut().enumerate() {
        let upper = params.diag_only || idx / n <= idx % n;
        if upper {
            *b = (pool.alpha[mr.start + idx] + 1e-10).ln();
        }
    }
    for j in 0..r {
        init_projection(pool, slot, j, params);
        pool.n_data[slot * pool.rc + j] = 1e-10;
    }
    if let Some(p) = prior {
        apply_prior(pool, params, slot, xn, p);
        stats.created_from_prior += 1;
    }
    pool.refresh_derived(slot);
    stats.created += 1;
    stats.rfs = pool.len;
    Some(slot)
}

/// Gives RF `slot` the local model `beta0 + g^T (x - c)` of the prior, encoded as the
/// sufficient statistics of `prior_weight` pseudo-samples spread isotropically with the
/// variance `sigma^2 = u^T diag(D)^-1 u` of the RF along the slope direction `u`, so
/// that real data revise it at the rate of that many samples. The RF is trustworthy at
/// once; its error statistics start at zero.
fn apply_prior(pool: &mut Pool, params: &Params, slot: usize, xn: &[f64], p: PriorInit<'_>) {
    let n = pool.n;
    let r = pool.n_reg[slot];
    let w0 = params.prior_weight;
    let so = slot * pool.rc;
    let mo = slot * pool.ml;
    let vr = slot * n..(slot + 1) * n;
    let mut gnorm = p.slope.iter().map(|g| g * g).sum::<f64>().sqrt();
    if gnorm < 1e-150 && gnorm > 0.0 {
        // the squares were subnormal: the direction would not have unit length
        gnorm = crate::pls::scaled_norm(p.slope);
    }
    // slope direction (the first axis for a flat prior)
    let o0 = so * n;
    for i in 0..n {
        pool.u[o0 + i] = if gnorm > 0.0 {
            p.slope[i] / gnorm
        } else if i == 0 {
            1.0
        } else {
            0.0
        };
    }
    let mut sigma2 = 0.0;
    for i in 0..n {
        let u = pool.u[o0 + i];
        sigma2 += u * u / pool.d[mo + params.diag_index(i)];
    }
    pool.beta0[slot] = p.value;
    pool.mean_x[vr.clone()].copy_from_slice(xn);
    pool.var_x[vr].fill(sigma2);
    let ss2 = w0 * sigma2;
    for j in 0..r {
        let s = so + j;
        pool.sum_w[s] = w0;
        pool.n_data[s] = w0;
        pool.ss_s2[s] = ss2;
        let o = s * n;
        if j == 0 {
            for i in 0..n {
                let u = pool.u[o + i];
                pool.p[o + i] = u;
                pool.ssx[o + i] = u * ss2;
                pool.sxy[o + i] = p.slope[i] * ss2;
            }
            pool.beta[s] = gnorm;
            pool.ss_y[s] = gnorm * ss2;
        } else {
            // U_j = P_j = e_j from init_projection: no slope, a pseudo-variance
            pool.ssx[o + j] = ss2;
        }
    }
    pool.trusted[slot] = true;
}

/// Prunes the narrower (larger trace of `D`) of the two most active RFs, as published
/// (the C library removes the wider one).
pub(crate) fn prune(
    pool: &mut Pool,
    params: &Params,
    stats: &mut OutputStats,
    journal: &mut Journal,
    i_max: usize,
    i_sec: usize,
) {
    let stride = if params.diag_only { 1 } else { pool.n + 1 };
    let victim = if pool.trace_d(i_max, stride) > pool.trace_d(i_sec, stride) {
        i_max
    } else {
        i_sec
    };
    // the victim's slot is overwritten by the last RF (whose slot keeps its data)
    journal.save_full(pool, victim);
    pool.swap_remove(victim);
    stats.pruned += 1;
    stats.rfs = pool.len;
}
