//! Documented limits on everything a user sizes or feeds in.
//!
//! **Sizes.** Every size that comes from a configuration, a constructor or a saved model
//! (`n_in` <= [`MAX_INPUTS`], `n_out` <= [`MAX_OUTPUTS`], `capacity` <= [`MAX_CAPACITY`],
//! `window` <= [`MAX_WINDOW`], the rows of an exact GP's `fit` batch <= [`MAX_CAPACITY`],
//! `max_iterations` <= [`MAX_ITERATIONS`], `line_search_iterations` <=
//! [`MAX_LINE_SEARCH_ITERATIONS`]) is checked, and the bytes the model's buffers will take
//! are computed with checked arithmetic ([`sogp_bytes`], [`spgp_bytes`], [`gpr_bytes`])
//! and compared with the memory budget [`MAX_MODEL_BYTES`], before anything is allocated.
//! Over a limit, the error names the key, the value and the limit; no configuration or
//! file can make the process abort on an allocation.
//!
//! **Values.** Configured hyperparameters lie in
//! [`MIN_HYPERPARAMETER`]`..=`[`MAX_HYPERPARAMETER`], normalisation factors in
//! [`MIN_NORM`]`..=`[`MAX_NORM`], `jitter` in `0..=`[`MAX_JITTER`], `novelty` in
//! `0..=`[`MAX_NOVELTY`]. A training sample must be finite and at most
//! [`MAX_MAGNITUDE`] in magnitude, in original units and after normalisation (and
//! subtraction of the prior mean); the quantities an update changes are kept at most
//! [`MAX_STATE`] in magnitude. Together these bound what one update can produce, so that
//! a finite sample that is accepted never makes a model quantity overflow; one that would
//! is refused and the model is unchanged (see `update` of [`crate::Sogp`],
//! [`crate::Spgp`], [`crate::Gpr`]).

use crate::config::GpConfig;
use crate::error::{GpError, Result};
use crate::hyperlearn::LearnObjective;

/// Largest input dimension `n_in`. Far beyond any arm (a 7-DOF arm's `[q, qd, qdd]` is
/// 21-D); it keeps the per-point cost of the kernel and `capacity x n_in` small numbers,
/// so that the memory budget below is the check that matters.
pub const MAX_INPUTS: usize = 1024;

/// Largest output dimension `n_out` (one GP, with its own matrices, per output).
pub const MAX_OUTPUTS: usize = 1024;

/// Largest `capacity`: basis vectors of a SOGP, pseudo-inputs of an SPGP, points of an
/// exact GP (also the largest `fit` batch of an exact GP). A SOGP or SPGP update costs
/// `O(capacity^2)` and an exact GP `O(capacity^3)` to fit, so far smaller values are
/// used in practice (the thesis uses 35 basis vectors); together with
/// [`MAX_MODEL_BYTES`] it keeps every size computation far from overflow.
pub const MAX_CAPACITY: usize = 100_000;

/// Largest `window` (SOGP's window of recent samples, SPGP's buffer, the subset an exact
/// GP optimises on). Online learning evaluates a likelihood on the whole window, so
/// real-time use needs far fewer (defaults 100, 2000 and 1000).
pub const MAX_WINDOW: usize = 1_000_000;

/// Memory budget of one model in bytes (4 GiB): the matrices and buffers of all outputs
/// (for a SOGP `M + 1` square matrices of `C`, `Q` and their rebuild work, the window and
/// the workspace of online hyperparameter learning; for an SPGP the `M x W` likelihood
/// workspace on its buffer; for an exact GP the `N x N` Cholesky factor and the
/// evidence workspace of the optimisation subset). Large enough for an exact GP of
/// about 10,000 points with 3 outputs; a configuration that needs more (for example
/// `capacity = 100000` for an exact GP, 80 GB per output) is refused with an error giving
/// the amount instead of an allocation failure that would abort the process.
pub const MAX_MODEL_BYTES: u64 = 4 << 30;

/// Largest `max_iterations` (NCG iterations of one optimisation). The thesis uses at
/// most a few hundred; an optimisation of up to `100 x max_iterations` evaluations must
/// end in bounded time.
pub const MAX_ITERATIONS: usize = 10_000;

/// Largest `line_search_iterations` (secant steps per line search; the thesis uses 25).
pub const MAX_LINE_SEARCH_ITERATIONS: usize = 1_000;

/// Largest magnitude of a training input or target that `update` and `fit` accept, in
/// original units and after normalisation (`|x_d|`, `|x_d / norm_in_d|`, `|y_j|`,
/// `|(y_j - m_j(x)) / norm_out_j|`).
///
/// Why 1e60: the highest-degree terms the models form from data are squares of
/// targets and inputs (`y^2` in the data-driven `sf^2`, `y^T K^{-1} y` in a likelihood,
/// squared distances `(x - x')^2 / l^2`), divided by a noise variance or multiplied by
/// an inverse squared lengthscale (at most about `1e13` inside the learners' box of
/// log-hyperparameters) and summed over up to [`MAX_WINDOW`] points: about
/// `1e120 x 1e13 x 1e6 ~ 1e139`, far below `f64::MAX ~ 1.8e308`. Anything a model of
/// physical data sees is many orders of magnitude smaller. A target of `1e200` (which
/// used to poison SOGP and SPGP for good) is refused.
pub const MAX_MAGNITUDE: f64 = 1e60;

/// Largest magnitude of a quantity an update changes (SOGP's `alpha`, `C`, `Q`; SPGP's
/// `b_w`, `w` and the factor `L_B`; an exact GP's `alpha` and `L^{-1} y`). An update
/// that would exceed it, or produce a non-finite value, is refused and the model is
/// unchanged. Why 1e200: predictions form sums of at most [`MAX_CAPACITY`]^2 products
/// of such a quantity with two kernel values, which stays finite with 100 orders of
/// magnitude to spare, while no model of data within [`MAX_MAGNITUDE`] comes near it
/// unless it has broken down numerically.
pub const MAX_STATE: f64 = 1e200;

/// Smallest normalisation factor (`norm_in`, `norm_out`). Dividing by it multiplies by
/// at most 1e100, a finite number (`norm_out = 1e-320`, a subnormal, made the reciprocal
/// infinite and every prediction NaN). Chosen far below any physical scale.
pub const MIN_NORM: f64 = 1e-100;

/// Largest normalisation factor (`norm_in`, `norm_out`), the mirror image of
/// [`MIN_NORM`].
pub const MAX_NORM: f64 = 1e100;

/// Smallest configured hyperparameter (`lengthscales`, `signal_variance`,
/// `noise_variance`, in normalised units): the kernel and its inverse squared
/// lengthscales stay finite and positive between this and [`MAX_HYPERPARAMETER`].
pub const MIN_HYPERPARAMETER: f64 = 1e-100;

/// Largest configured hyperparameter (and `noise_floor`); see [`MIN_HYPERPARAMETER`].
pub const MAX_HYPERPARAMETER: f64 = 1e100;

/// Largest `jitter` (relative to `sf^2`; 1 already doubles the diagonal of the
/// factorised kernel matrices).
pub const MAX_JITTER: f64 = 1.0;

/// Largest `novelty` (relative to `k(x, x)`, which the novelty `gamma` never exceeds:
/// above 1 no point after the first would become a basis vector).
pub const MAX_NOVELTY: f64 = 1.0;

/// Largest count a loaded model may hold (updates, steps, evaluations, ...): `2^53`,
/// which a learner at a million updates a second reaches after 285 years, so that no
/// count of a saved model can overflow when it is incremented.
pub const MAX_COUNT: u64 = 1 << 53;

/// Checks counts of a loaded model against [`MAX_COUNT`].
pub(crate) fn check_counts(path: &str, counts: &[(&str, u64)]) -> Result<()> {
    for &(field, v) in counts {
        if v > MAX_COUNT {
            return Err(crate::error::invalid_model(
                if path.is_empty() {
                    field.to_string()
                } else {
                    format!("{path}.{field}")
                },
                format!("{v} is above MAX_COUNT = 2^53"),
            ));
        }
    }
    Ok(())
}

const F: u64 = 8; // bytes per f64 / usize / u64

/// Bytes of the buffers of a SOGP ([`crate::Sogp`]) with `capacity` basis vectors, a
/// window of `window` samples, `n_in` inputs and `n_out` outputs, learning with
/// `objective` if `optimise`. `None` on overflow.
pub fn sogp_bytes(
    capacity: usize,
    window: usize,
    n_in: usize,
    n_out: usize,
    optimise: Option<LearnObjective>,
) -> Option<u64> {
    let (m, w, d, n_out) = (capacity as u64, window as u64, n_in as u64, n_out as u64);
    let ld = m.checked_add(1)?;
    let ld2 = ld.checked_mul(ld)?;
    // C, Q, the rebuild factor, and RebuildWork's lb, lw, g, ct, qt: 8 matrices.
    let mats = ld2.checked_mul(8)?;
    // bv, window and RebuildWork's data copy: (ld + w) x (d + 3) twice, plus vectors.
    let data = ld
        .checked_add(w)?
        .checked_mul(d.checked_add(3)?)?
        .checked_mul(2)?;
    let vecs = ld.checked_mul(16)?;
    let mut per_output = mats.checked_add(data)?.checked_add(vecs)?;
    if let Some(objective) = optimise {
        let cap = ld.checked_add(w)?;
        let ws = match objective {
            LearnObjective::Exact => cap.checked_mul(cap)?.checked_mul(3)?,
            _ => ld2
                .checked_mul(4)?
                .checked_add(ld.checked_mul(cap)?.checked_mul(4)?)?,
        };
        let learner = cap
            .checked_mul(d.checked_add(5)?)?
            .checked_add(ws)?
            .checked_add(d.checked_mul(16)?)?;
        per_output = per_output.checked_add(learner)?;
    }
    per_output.checked_mul(n_out)?.checked_mul(F)
}

/// Bytes of the buffers of an SPGP ([`crate::Spgp`]) with `capacity` pseudo-inputs, a
/// buffer of `window` samples, `n_in` inputs and `n_out` outputs. `None` on overflow.
pub fn spgp_bytes(capacity: usize, window: usize, n_in: usize, n_out: usize) -> Option<u64> {
    let (m, w, d, n_out) = (capacity as u64, window as u64, n_in as u64, n_out as u64);
    let m2 = m.checked_mul(m)?;
    // L, L_B, the rollback copies of both, and the likelihood workspace's four M x M.
    let mats = m2.checked_mul(8)?;
    // The likelihood workspace's four M x W matrices.
    let mw = m.checked_mul(w)?.checked_mul(4)?;
    // The buffer and the optimisation snapshot: W x (d + 2) each, plus vectors.
    let data = w.checked_mul(d.checked_add(2)?)?.checked_mul(2)?;
    let vecs = w.checked_mul(4)?.checked_add(m.checked_mul(16)?)?;
    // Pseudo-inputs, NCG (7 vectors) and the parameter vector over all of Z.
    let params = m
        .checked_mul(d)?
        .checked_add(d)?
        .checked_add(2)?
        .checked_mul(9)?;
    let per_output = mats
        .checked_add(mw)?
        .checked_add(data)?
        .checked_add(vecs)?
        .checked_add(params)?;
    per_output.checked_mul(n_out)?.checked_mul(F)
}

/// Bytes of the buffers of an exact GP ([`crate::Gpr`]) holding up to `points` points of
/// `n_in` inputs for `n_out` outputs, optimising its hyperparameters on `opt_points`
/// points (0: no optimisation). `None` on overflow.
pub fn gpr_bytes(points: usize, n_in: usize, n_out: usize, opt_points: usize) -> Option<u64> {
    let (n, d, n_out, o) = (points as u64, n_in as u64, n_out as u64, opt_points as u64);
    let per_output = n
        .checked_mul(n)?
        .checked_add(n.checked_mul(d.checked_add(5)?)?)?;
    // The evidence workspace (three o x o matrices) and the subset copy, one at a time.
    let opt = o
        .checked_mul(o)?
        .checked_mul(3)?
        .checked_add(o.checked_mul(d + 1)?)?;
    per_output
        .checked_mul(n_out)?
        .checked_add(opt)?
        .checked_mul(F)
}

/// `bytes` as a short human-readable amount.
pub(crate) fn human_bytes(bytes: u64) -> String {
    const UNITS: [&str; 6] = ["B", "KiB", "MiB", "GiB", "TiB", "PiB"];
    let mut v = bytes as f64;
    let mut u = 0;
    while v >= 1024.0 && u + 1 < UNITS.len() {
        v /= 1024.0;
        u += 1;
    }
    if u == 0 {
        format!("{bytes} B")
    } else {
        format!("{v:.1} {}", UNITS[u])
    }
}

/// Checks `value <= limit` for a size key.
pub(crate) fn check_size(
    field: &'static str,
    value: usize,
    limit: usize,
    name: &str,
) -> Result<()> {
    if value > limit {
        return Err(GpError::InvalidConfig {
            field,
            reason: format!("{field} = {value} is above the limit {name} = {limit}"),
        });
    }
    Ok(())
}

/// Which model a memory check is for.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Model {
    Sogp,
    Spgp,
    Gpr,
}

/// The bytes of `model` for the sizes of `cfg` with `capacity` and `window` as given.
fn bytes_of(
    model: Model,
    cfg: &GpConfig,
    capacity: usize,
    window: usize,
    n_in: usize,
    n_out: usize,
) -> Option<u64> {
    match model {
        Model::Sogp => sogp_bytes(
            capacity,
            window,
            n_in,
            n_out,
            cfg.optimise.then_some(cfg.learn_objective),
        ),
        Model::Spgp => spgp_bytes(capacity, window, n_in, n_out),
        // The optimisation subset is at most the window and at most the points.
        Model::Gpr => gpr_bytes(
            capacity,
            n_in,
            n_out,
            if cfg.optimise {
                window.min(capacity)
            } else {
                0
            },
        ),
    }
}

/// Checks that `model` with `capacity` and `window` (the values in use, defaults
/// resolved) fits the memory budget; the error names the key whose reduction to its
/// default would make it fit (`capacity`, else `window`), the sizes and the limit.
pub(crate) fn check_memory(
    model: Model,
    cfg: &GpConfig,
    capacity: usize,
    window: usize,
    n_in: usize,
    n_out: usize,
    defaults: (usize, usize),
) -> Result<()> {
    let bytes = bytes_of(model, cfg, capacity, window, n_in, n_out);
    if let Some(b) = bytes
        && b <= MAX_MODEL_BYTES
    {
        return Ok(());
    }
    let fits = |c: usize, w: usize| {
        bytes_of(model, cfg, c, w, n_in, n_out).is_some_and(|b| b <= MAX_MODEL_BYTES)
    };
    let field = if fits(capacity.min(defaults.0), window) {
        "capacity"
    } else if fits(capacity, window.min(defaults.1)) {
        "window"
    } else if capacity > defaults.0 {
        "capacity"
    } else if window > defaults.1 {
        "window"
    } else if n_in >= n_out {
        "n_in"
    } else {
        "n_out"
    };
    let value = match field {
        "capacity" => capacity,
        "window" => window,
        "n_in" => n_in,
        _ => n_out,
    };
    let amount = match bytes {
        Some(b) => format!("{} ({b} bytes)", human_bytes(b)),
        None => "more bytes than a 64-bit count holds".to_string(),
    };
    Err(GpError::InvalidConfig {
        field,
        reason: format!(
            "{field} = {value} needs {amount} of buffers (for capacity {capacity}, window \
             {window}, {n_in} inputs, {n_out} outputs), over the memory budget \
             MAX_MODEL_BYTES = {} ({MAX_MODEL_BYTES} bytes)",
            human_bytes(MAX_MODEL_BYTES)
        ),
    })
}

/// Checks `n_in` and `n_out` against [`MAX_INPUTS`] and [`MAX_OUTPUTS`] (and that both
/// are at least 1).
pub(crate) fn check_dims(n_in: usize, n_out: usize) -> Result<()> {
    if n_in == 0 || n_out == 0 {
        return Err(GpError::InvalidConfig {
            field: if n_in == 0 { "n_in" } else { "n_out" },
            reason: "must be at least 1".into(),
        });
    }
    check_size("n_in", n_in, MAX_INPUTS, "MAX_INPUTS")?;
    check_size("n_out", n_out, MAX_OUTPUTS, "MAX_OUTPUTS")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn budget_arithmetic() {
        // The defaults: a 35-BV SOGP with a window of 100 on 21 inputs, 7 outputs.
        let b = sogp_bytes(35, 100, 21, 7, Some(LearnObjective::Vfe)).unwrap();
        assert!((1_000_000..10_000_000).contains(&b), "{b}");
        // The capacity = 100000 for an exact GP: 80 GB per output.
        let g = gpr_bytes(100_000, 3, 2, 0).unwrap();
        assert!(g >= 160_000_000_000, "{g}");
        assert!(gpr_bytes(1000, 21, 7, 1000).unwrap() < MAX_MODEL_BYTES);
        assert!(spgp_bytes(35, 2000, 21, 7).unwrap() < MAX_MODEL_BYTES);
        assert_eq!(sogp_bytes(usize::MAX, 1, 1, 1, None), None);
        assert_eq!(spgp_bytes(1, usize::MAX, 2, 1), None);
        assert_eq!(gpr_bytes(usize::MAX, 1, 1, 0), None);
        assert_eq!(human_bytes(512), "512 B");
        assert_eq!(human_bytes(3 << 30), "3.0 GiB");
    }
}
