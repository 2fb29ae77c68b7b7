//! Initial hyperparameters optimised offline on a batch (thesis 5.3: the GPs' initial
//! hyperparameters were optimised offline on data from motor babbling, then refined
//! online).
//!
//! For each output, on a random subset of at most `capacity + PRETRAIN_POINTS` samples of
//! the batch (normalised inputs, targets minus the prior mean), the first `capacity` of
//! which serve as inducing inputs: start from the data-driven values of [`crate::init`]
//! (not from initial values the configuration sets: those are what this replaces), then
//! minimise the model's own
//! sparse objective (VFE for a SOGP unless `learn_objective` says otherwise, FITC for an
//! SPGP) by NCG with the configuration's options. The model learns nothing else from the
//! batch: its posterior starts empty, as without a batch.

use crate::config::GpConfig;
use crate::error::{GpError, Result, all_finite, at_most};
use crate::init::initial_hyperparameters;
use crate::kernel::Hyperparameters;
use crate::ncg::Ncg;
use crate::rng::SplitMix64;
use crate::sparse_evidence::{SparseObjective, SparseWorkspace};
use crate::stats::{OptimiseReport, finite_or_max};

/// Samples besides the inducing inputs that the offline optimisation uses per output.
pub const PRETRAIN_POINTS: usize = 400;

/// Smallest batch worth optimising on.
pub const MIN_SAMPLES: usize = 16;

/// Largest magnitude of a log-hyperparameter explored (as online).
const MAX_LOG: f64 = 15.0;

/// Optimises the hyperparameters of one output on `n` row-major normalised inputs `x`
/// (`d` columns) with targets `y`; returns them and the optimisation report.
pub(crate) fn optimise_initial(
    config: &GpConfig,
    objective: SparseObjective,
    x: &[f64],
    y: &[f64],
    n: usize,
    d: usize,
) -> Result<(Hyperparameters, OptimiseReport)> {
    let m_cap = config.capacity.unwrap_or(crate::sogp::DEFAULT_CAPACITY);
    if n < MIN_SAMPLES {
        return Err(GpError::InvalidData(format!(
            "initial hyperparameters need at least {MIN_SAMPLES} samples, the batch has {n}"
        )));
    }
    let k = n.min(m_cap + PRETRAIN_POINTS);
    let idx = SplitMix64::new(config.seed ^ 0x5eed_ba66).subset(n, k);
    let mut xs = Vec::with_capacity(k * d);
    let mut ys = Vec::with_capacity(k);
    for &i in &idx {
        xs.extend_from_slice(&x[i * d..(i + 1) * d]);
        ys.push(y[i]);
    }
    let m = m_cap.min(k / 2);
    // Start from the data (the configuration's fixed values are what this replaces).
    let from_data = GpConfig {
        lengthscales: None,
        signal_variance: None,
        noise_variance: None,
        ..config.clone()
    };
    let hp0 = initial_hyperparameters(&from_data, &xs, &ys, k, d)?;
    let mut hp = hp0.clone();
    let mut ws = SparseWorkspace::new(k, m, d);
    let jitter = config.jitter.unwrap_or(1e-6).max(1e-6);
    let mut p0 = vec![0.0; hp.n_params()];
    hp0.to_params(&mut p0);
    let mut ncg = Ncg::new(&p0, config.ncg_options());
    let z = xs[..m * d].to_vec();
    let mut f = |p: &[f64], g: &mut [f64]| {
        if p.iter().any(|v| !at_most(v.abs(), MAX_LOG)) {
            return f64::NAN;
        }
        hp.set_params(p);
        ws.nlml(objective, &hp, &z, m, &xs, &ys, k, jitter, Some(g), None)
            .unwrap_or(f64::NAN)
    };
    let status = ncg.minimise(&mut f);
    if !ncg.best_value().is_finite() || !all_finite(ncg.best()) {
        return Err(GpError::NotPositiveDefinite(
            "the sparse objective at the initial hyperparameters",
        ));
    }
    let mut best = hp0;
    best.set_params(ncg.best());
    Ok((
        best,
        OptimiseReport {
            initial_nlml: finite_or_max(ncg.initial_value()),
            final_nlml: finite_or_max(ncg.best_value()),
            iterations: ncg.iterations(),
            evaluations: ncg.evaluations(),
            status,
            points: k,
        },
    ))
}
