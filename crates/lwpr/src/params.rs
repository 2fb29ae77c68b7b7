//! The validated, expanded form of an [`LwprConfig`] that the algorithm reads.

use crate::config::{Kernel, LwprConfig, MatrixSpec, PoolFullPolicy, expand_norm};
use crate::error::{LwprError, Result, fmt_num};
use crate::limits::{MAX_INPUTS, MAX_MODEL_BYTES, MAX_OUTPUTS, MAX_RFS, human_bytes, model_bytes};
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
    /// Outlier gate: refuse a sample whose residual exceeds this many confidence bounds.
    pub outlier_gate: Option<f64>,
}

fn bad(msg: String) -> LwprError {
    LwprError::InvalidConfig(msg)
}

/// Checks that `v` lies in the open interval `(lo, hi)`.
fn check_open(name: &str, v: f64, lo: f64, hi: f64) -> Result<()> {
    if v.is_finite() && v > lo && v < hi {
        Ok(())
    } else {
        Err(bad(format!(
            "`{name}` = {} must lie in ({lo}, {hi})",
            fmt_num(v)
        )))
    }
}

fn check_range(name: &str, v: f64, lo: f64, hi: f64, lo_open: bool) -> Result<()> {
    let ok = v.is_finite() && (if lo_open { v > lo } else { v >= lo }) && v <= hi;
    if ok {
        Ok(())
    } else {
        let l = if lo_open { "(" } else { "[" };
        Err(bad(format!(
            "`{name}` = {} must lie in {l}{lo}, {hi}]",
            fmt_num(v)
        )))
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
    if let Some(v) = full.iter().find(|v| !v.is_finite()) {
        return Err(bad(format!("`init_D` has a non-finite entry ({v})")));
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
    let m = cholesky_upper(&full, n).ok_or_else(|| {
        let given = match spec {
            MatrixSpec::Scalar(a) => format!(" (got {})", fmt_num(*a)),
            MatrixSpec::Diagonal(v) => v
                .iter()
                .find(|a| a.is_nan() || **a <= 0.0)
                .map_or_else(String::new, |a| {
                    format!(" (got a diagonal entry {})", fmt_num(*a))
                }),
            MatrixSpec::Full(_) => String::new(),
        };
        bad(format!(
            "`init_D` must be positive definite: a positive number, positive diagonal \
             entries or a symmetric positive definite matrix{given}"
        ))
    })?;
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
                    "`init_alpha` entries must be positive and finite, got {}",
                    fmt_num(a)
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

/// Checks the sizes of a model against the documented limits (`crate::limits`) with
/// checked arithmetic; returns the number of projections per RF. Nothing is allocated.
fn check_sizes(cfg: &LwprConfig, n_in: usize, n_out: usize) -> Result<usize> {
    if n_in == 0 || n_out == 0 {
        return Err(bad(format!(
            "the model needs at least one input and one output (got n_in = {n_in}, n_out = {n_out})"
        )));
    }
    if n_in > MAX_INPUTS {
        return Err(bad(format!(
            "`n_in` = {n_in} exceeds the limit of {MAX_INPUTS} inputs (MAX_INPUTS)"
        )));
    }
    if n_out > MAX_OUTPUTS {
        return Err(bad(format!(
            "`n_out` = {n_out} exceeds the limit of {MAX_OUTPUTS} outputs (MAX_OUTPUTS)"
        )));
    }
    if cfg.max_rfs == 0 || cfg.max_rfs > MAX_RFS {
        return Err(bad(format!(
            "`max_rfs` = {} must lie in 1..={MAX_RFS} (MAX_RFS)",
            cfg.max_rfs
        )));
    }
    let max_proj = match cfg.max_projections {
        Some(0) => {
            return Err(bad(format!(
                "`max_projections` = 0 must lie in 1..={n_in} (n_in; larger values mean n_in)"
            )));
        }
        Some(p) => p.min(n_in),
        None => n_in.min(10),
    };
    let ml = if cfg.diag_only { n_in } else { n_in * n_in };
    let within =
        model_bytes(n_in, n_out, ml, max_proj, cfg.max_rfs).filter(|&b| b <= MAX_MODEL_BYTES);
    if within.is_none() {
        let need = model_bytes(n_in, n_out, ml, max_proj, cfg.max_rfs)
            .map_or_else(|| "more than 2^64 bytes".to_string(), human_bytes);
        return Err(bad(format!(
            "`max_rfs` = {} needs {need} for {n_out} output(s) with n_in = {n_in}, \
             {max_proj} projection(s) per receptive field{}, more than the limit of {} \
             (MAX_MODEL_BYTES); lower `max_rfs` or `max_projections`",
            cfg.max_rfs,
            if cfg.diag_only {
                ""
            } else {
                " and a full metric"
            },
            human_bytes(MAX_MODEL_BYTES)
        )));
    }
    Ok(max_proj)
}

/// Checks that `v` is finite and `> lo` (`lo_open`) or `>= lo`.
fn check_lower(name: &str, v: f64, lo: f64, lo_open: bool) -> Result<()> {
    let ok = v.is_finite() && (if lo_open { v > lo } else { v >= lo });
    if ok {
        Ok(())
    } else {
        let rel = if lo_open { ">" } else { ">=" };
        Err(bad(format!(
            "`{name}` = {} must be finite and {rel} {}",
            fmt_num(v),
            fmt_num(lo)
        )))
    }
}

impl Params {
    /// Validates `cfg` for a model with `n_in` inputs and `n_out` outputs: sizes against
    /// the limits first (before anything is allocated), then every value.
    pub fn new(cfg: &LwprConfig, n_in: usize, n_out: usize) -> Result<Params> {
        let max_proj = check_sizes(cfg, n_in, n_out)?;
        let n = n_in;
        let (init_d, init_m) = expand_init_d(&cfg.init_d, n, cfg.diag_only)?;
        let init_alpha = expand_init_alpha(&cfg.init_alpha, n, cfg.diag_only)?;
        check_open("w_gen", cfg.w_gen, 0.0, 1.0)?;
        check_lower("w_prune", cfg.w_prune, 0.0, true)?;
        check_lower("penalty", cfg.penalty, 0.0, false)?;
        check_lower("meta_rate", cfg.meta_rate, 0.0, true)?;
        check_range("init_lambda", cfg.init_lambda, 0.0, 1.0, true)?;
        check_range("final_lambda", cfg.final_lambda, 0.0, 1.0, true)?;
        check_range("tau_lambda", cfg.tau_lambda, 0.0, 1.0, false)?;
        // a normal (not subnormal) number, so that 1 / init_S2 is finite
        check_lower("init_S2", cfg.init_s2, f64::MIN_POSITIVE, false)?;
        check_lower("add_threshold", cfg.add_threshold, 0.0, true)?;
        check_range("cutoff", cfg.cutoff, 0.0, 1.0, false)?;
        let prior_weight = cfg.prior_weight.unwrap_or(2.0 * n as f64 + 1.0);
        check_lower("prior_weight", prior_weight, 0.0, true)?;
        check_lower("prior_tol", cfg.prior_tol, 0.0, true)?;
        if let Some(k) = cfg.outlier_gate {
            check_lower("outlier_gate", k, 0.0, true)?;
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
            outlier_gate: cfg.outlier_gate,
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
