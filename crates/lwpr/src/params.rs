//! The validated, expanded form of an [`LwprConfig`] that the algorithm reads.

use crate::config::{Kernel, LwprConfig, MatrixSpec, PoolFullPolicy, expand_norm};
use crate::error::{LwprError, Result};
use crate::linalg::{cholesky_upper, gram_upper};

/// Validated parameters, with the metric initialisation expanded to the storage layout:
/// `m_len = n_in` entries (the diagonal) when `diag_only`, else `n_in^2` (row-major, `D`
/// full symmetric, `M` upper triangular).
#[derive(Clone, Debug)]
pub(crate) struct Params {
    pub n_in: usize,
    pub n_out: usize,
    pub diag_only: bool,
    pub m_len: usize,
    pub init_d: Vec<f64>,
    pub init_m: Vec<f64>,
    pub init_alpha: Vec<f64>,
    pub w_gen: f64,
    pub w_prune: f64,
    /// `penalty / n_in`, as the reference uses it.
    pub penalty: f64,
    pub meta: bool,
    pub meta_rate: f64,
    pub update_d: bool,
    pub init_lambda: f64,
    pub final_lambda: f64,
    pub tau_lambda: f64,
    pub init_s2: f64,
    pub add_threshold: f64,
    pub kernel: Kernel,
    pub norm_in: Vec<f64>,
    pub inv_norm_in: Vec<f64>,
    pub norm_out: Vec<f64>,
    pub cutoff: f64,
    pub max_rfs: usize,
    pub max_proj: usize,
    /// Projections of a new RF without template: 2, or 1 when `n_in = 1` (capped).
    pub init_reg: usize,
    pub pool_full: PoolFullPolicy,
    pub prior_weight: f64,
    pub prior_tol: f64,
}

fn bad(msg: String) -> LwprError {
    LwprError::InvalidConfig(msg)
}

fn check_range(name: &str, v: f64, lo: f64, hi: f64, lo_open: bool) -> Result<()> {
    let ok = v.is_finite() && (if lo_open { v > lo } else { v >= lo }) && v <= hi;
    if ok {
        Ok(())
    } else {
        let l = if lo_open { "(" } else { "[" };
        Err(bad(format!("`{name}` = {v} must lie in {l}{lo}, {hi}]")))
    }
}

/// Expands `init_D` into (D, M) in the storage layout.
fn expand_init_d(spec: &MatrixSpec, n: usize, diag_only: bool) -> Result<(Vec<f64>, Vec<f64>)> {
    let full: Vec<f64> = match spec {
        MatrixSpec::Scalar(a) => {
            let mut d = vec![0.0; n * n];
            for i in 0..n {
                d[i * n + i] = *a;
            }
            d
        }
        MatrixSpec::Diagonal(v) => {
            if v.len() != n {
                return Err(bad(format!(
                    "`init_D` list has {} entries, expected {n}",
                    v.len()
                )));
            }
            let mut d = vec![0.0; n * n];
            for i in 0..n {
                d[i * n + i] = v[i];
            }
            d
        }
        MatrixSpec::Full(rows) => {
            if rows.len() != n || rows.iter().any(|r| r.len() != n) {
                return Err(bad(format!("`init_D` matrix must be {n} x {n}")));
            }
            rows.iter().flatten().copied().collect()
        }
    };
    if full.iter().any(|v| !v.is_finite()) {
        return Err(bad("`init_D` has non-finite entries".into()));
    }
    for i in 0..n {
        for j in 0..i {
            let (a, b) = (full[i * n + j], full[j * n + i]);
            if (a - b).abs() > 1e-12 * (1.0 + a.abs().max(b.abs())) {
                return Err(bad(format!("`init_D` is not symmetric at ({i}, {j})")));
            }
        }
    }
    let off_diag = (0..n).any(|i| (0..n).any(|j| i != j && full[i * n + j] != 0.0));
    if diag_only && off_diag {
        return Err(bad(
            "`init_D` has off-diagonal entries but `diag_only` is true".into(),
        ));
    }
    let m =
        cholesky_upper(&full, n).ok_or_else(|| bad("`init_D` must be positive definite".into()))?;
    if diag_only {
        let d: Vec<f64> = (0..n).map(|i| full[i * n + i]).collect();
        let m: Vec<f64> = (0..n).map(|i| m[i * n + i]).collect();
        Ok((d, m))
    } else {
        let mut d = vec![0.0; n * n];
        gram_upper(&m, &mut d, n);
        Ok((d, m))
    }
}

/// Expands `init_alpha` into the storage layout (row-major upper triangle when full).
fn expand_init_alpha(spec: &MatrixSpec, n: usize, diag_only: bool) -> Result<Vec<f64>> {
    let full: Vec<f64> = match spec {
        MatrixSpec::Scalar(a) => vec![*a; n * n],
        MatrixSpec::Diagonal(v) => {
            if v.len() != n {
                return Err(bad(format!(
                    "`init_alpha` list has {} entries, expected {n}",
                    v.len()
                )));
            }
            // element (r, c) of M gets the geometric mean of the rates of inputs r and c
            let mut a = vec![0.0; n * n];
            for r in 0..n {
                for c in 0..n {
                    a[r * n + c] = (v[r] * v[c]).sqrt();
                }
            }
            a
        }
        MatrixSpec::Full(rows) => {
            if rows.len() != n || rows.iter().any(|r| r.len() != n) {
                return Err(bad(format!("`init_alpha` matrix must be {n} x {n}")));
            }
            rows.iter().flatten().copied().collect()
        }
    };
    for r in 0..n {
        for c in r..n {
            let a = full[r * n + c];
            if !(a.is_finite() && a > 0.0) {
                return Err(bad(format!(
                    "`init_alpha` entries must be positive and finite, got {a}"
                )));
            }
        }
    }
    if diag_only {
        Ok((0..n).map(|i| full[i * n + i]).collect())
    } else {
        let mut a = full;
        for r in 0..n {
            for c in 0..r {
                a[r * n + c] = 0.0;
            }
        }
        Ok(a)
    }
}

impl Params {
    /// Validates `cfg` for a model with `n_in` inputs and `n_out` outputs.
    pub fn new(cfg: &LwprConfig, n_in: usize, n_out: usize) -> Result<Params> {
        if n_in == 0 || n_out == 0 {
            return Err(bad(format!(
                "the model needs at least one input and one output (got {n_in} and {n_out})"
            )));
        }
        let n = n_in;
        let (init_d, init_m) = expand_init_d(&cfg.init_d, n, cfg.diag_only)?;
        let init_alpha = expand_init_alpha(&cfg.init_alpha, n, cfg.diag_only)?;
        check_range("w_gen", cfg.w_gen, 0.0, 1.0, true)?;
        if !(cfg.w_prune.is_finite() && cfg.w_prune > 0.0) {
            return Err(bad(format!("`w_prune` = {} must be positive", cfg.w_prune)));
        }
        if !(cfg.penalty.is_finite() && cfg.penalty >= 0.0) {
            return Err(bad(format!("`penalty` = {} must be >= 0", cfg.penalty)));
        }
        if !(cfg.meta_rate.is_finite() && cfg.meta_rate > 0.0) {
            return Err(bad(format!(
                "`meta_rate` = {} must be positive",
                cfg.meta_rate
            )));
        }
        check_range("init_lambda", cfg.init_lambda, 0.0, 1.0, true)?;
        check_range("final_lambda", cfg.final_lambda, 0.0, 1.0, true)?;
        check_range("tau_lambda", cfg.tau_lambda, 0.0, 1.0, false)?;
        if !(cfg.init_s2.is_finite() && cfg.init_s2 > 0.0) {
            return Err(bad(format!("`init_S2` = {} must be positive", cfg.init_s2)));
        }
        if !(cfg.add_threshold.is_finite() && cfg.add_threshold > 0.0) {
            return Err(bad(format!(
                "`add_threshold` = {} must be positive",
                cfg.add_threshold
            )));
        }
        check_range("cutoff", cfg.cutoff, 0.0, 1.0, false)?;
        if cfg.max_rfs == 0 {
            return Err(bad("`max_rfs` must be at least 1".into()));
        }
        let max_proj = match cfg.max_projections {
            Some(0) => return Err(bad("`max_projections` must be at least 1".into())),
            Some(p) => p.min(n),
            None => n.min(10),
        };
        let prior_weight = cfg.prior_weight.unwrap_or(2.0 * n as f64 + 1.0);
        if !(prior_weight.is_finite() && prior_weight > 0.0) {
            return Err(bad(format!(
                "`prior_weight` = {prior_weight} must be positive"
            )));
        }
        if !(cfg.prior_tol.is_finite() && cfg.prior_tol > 0.0) {
            return Err(bad(format!(
                "`prior_tol` = {} must be positive",
                cfg.prior_tol
            )));
        }
        let norm_in = expand_norm("norm_in", &cfg.norm_in, n)?;
        let norm_out = expand_norm("norm_out", &cfg.norm_out, n_out)?;
        let inv_norm_in = norm_in.iter().map(|v| 1.0 / v).collect();
        Ok(Params {
            n_in,
            n_out,
            diag_only: cfg.diag_only,
            m_len: if cfg.diag_only { n } else { n * n },
            init_d,
            init_m,
            init_alpha,
            w_gen: cfg.w_gen,
            w_prune: cfg.w_prune,
            penalty: cfg.penalty / n as f64,
            meta: cfg.meta,
            meta_rate: cfg.meta_rate,
            update_d: cfg.update_d,
            init_lambda: cfg.init_lambda,
            final_lambda: cfg.final_lambda,
            tau_lambda: cfg.tau_lambda,
            init_s2: cfg.init_s2,
            add_threshold: cfg.add_threshold,
            kernel: cfg.kernel,
            norm_in,
            inv_norm_in,
            norm_out,
            cutoff: cfg.cutoff,
            max_rfs: cfg.max_rfs,
            max_proj,
            init_reg: if n > 1 { 2.min(max_proj) } else { 1 },
            pool_full: cfg.pool_full,
            prior_weight,
            prior_tol: cfg.prior_tol,
        })
    }

    /// Index of diagonal element `i` of a metric in the storage layout.
    #[inline]
    pub fn diag_index(&self, i: usize) -> usize {
        if self.diag_only { i } else { i * self.n_in + i }
    }
}
