//! Initial hyperparameters: the configured values where given, otherwise values chosen
//! from the training data (after normalisation and minus the prior mean).
//!
//! Unset values are chosen as: lengthscale `l_d = std(x_d) sqrt(D)` (so that the typical
//! scaled squared distance between two points is about 2 in any dimension; `1` for a
//! constant input), `sf^2 = mean(y^2)` (the GP is zero-mean around the prior), and
//! `sn^2 = sf^2 / 4` (Snelson's initialisation, `docs/algorithms.md`, "SE-ARD kernel"), at least the
//! noise floor. Without data the defaults are `l = 1`, `sf^2 = 1`, `sn^2 = 0.1`.
//! SPGP's batch fit starts from `l_d = std(x_d)` instead
//! ([`initial_batch_hyperparameters`]).

use crate::config::GpConfig;
use crate::error::Result;
use crate::kernel::{Hyperparameters, KernelKind};

/// Whether the configuration leaves any hyperparameter to be chosen from data.
pub fn needs_data(cfg: &GpConfig) -> bool {
    cfg.lengthscales.is_none() || cfg.signal_variance.is_none() || cfg.noise_variance.is_none()
}

/// The sample standard deviation of input dimension `d` (`None` without spread).
fn input_std(x: &[f64], n: usize, n_in: usize, d: usize) -> Option<f64> {
    if n < 2 {
        return None;
    }
    let mean = (0..n).map(|i| x[i * n_in + d]).sum::<f64>() / n as f64;
    let var = (0..n)
        .map(|i| (x[i * n_in + d] - mean).powi(2))
        .sum::<f64>()
        / (n - 1) as f64;
    (var > 1e-24).then(|| var.sqrt())
}

/// The data-driven lengthscale of input dimension `d`: `std(x_d) sqrt(D)` (`1` without
/// spread).
fn data_lengthscale(x: &[f64], n: usize, n_in: usize, d: usize) -> f64 {
    input_std(x, n, n_in, d).map_or(1.0, |s| s * (n_in as f64).sqrt())
}

/// The RMS of the data-driven lengthscales (the isotropic kernel's choice).
fn data_lengthscale_rms(x: &[f64], n: usize, n_in: usize) -> f64 {
    let ss: f64 = (0..n_in)
        .map(|d| data_lengthscale(x, n, n_in, d).powi(2))
        .sum();
    (ss / n_in as f64).sqrt()
}

/// `(sf^2, sn^2)` from the configuration or the targets.
fn variances(cfg: &GpConfig, y: &[f64], n: usize) -> (f64, f64) {
    let signal = match cfg.signal_variance {
        Some(v) => v,
        None if n >= 1 => {
            let ms = y[..n].iter().map(|v| v * v).sum::<f64>() / n as f64;
            if ms > 1e-24 { ms } else { 1.0 }
        }
        None => 1.0,
    };
    let noise = match cfg.noise_variance {
        Some(v) => v,
        None if n >= 1 => (signal / 4.0).max(cfg.noise_floor * 10.0),
        None => (0.1 * signal).max(cfg.noise_floor * 10.0),
    };
    (signal, noise)
}

/// Hyperparameters for `n` row-major points `x` (`n x n_in`) with targets `y`.
pub fn initial_hyperparameters(
    cfg: &GpConfig,
    x: &[f64],
    y: &[f64],
    n: usize,
    n_in: usize,
) -> Result<Hyperparameters> {
    let lengthscales = match &cfg.lengthscales {
        Some(l) => l.clone(),
        None if cfg.kernel == KernelKind::Se => vec![data_lengthscale_rms(x, n, n_in)],
        None => (0..n_in).map(|d| data_lengthscale(x, n, n_in, d)).collect(),
    };
    with_lengthscales(cfg, y, n, n_in, &lengthscales)
}

/// The hyperparameters with `lengthscales` and the variances chosen from the targets
/// `y` (or set in `cfg`).
fn with_lengthscales(
    cfg: &GpConfig,
    y: &[f64],
    n: usize,
    n_in: usize,
    lengthscales: &[f64],
) -> Result<Hyperparameters> {
    let (signal, noise) = variances(cfg, y, n);
    Hyperparameters::new(
        cfg.kernel,
        n_in,
        lengthscales,
        signal,
        noise,
        cfg.noise_floor,
    )
}

/// The start of a batch optimisation of pseudo-inputs and hyperparameters
/// ([`crate::Spgp::fit`]): as [`initial_hyperparameters`], except that an unset
/// lengthscale is the input's spread itself, `l_d = std(x_d)` (`1` for a constant
/// input), not `std(x_d) sqrt(D)`.
///
/// Starting NCG from the smooth `sqrt(D)` scale, the lengthscales of many inputs must
/// all shrink before pseudo-inputs become local: on 21-input arm data
/// (`tests/spgp_gpy_parity.rs`, M = 35, 200 iterations) the FITC likelihood reached
/// `-1097` from `std sqrt(D)`, `-1167` from `2 std`, `-1206` from `std / 2` and
/// `-1326` from `std` (GPy's default `l = 1` on standardised inputs; GPy reaches `-1417`
/// in 1000 evaluations). In few dimensions the two starts differ little
/// (`sqrt(2)` in 2-D).
pub fn initial_batch_hyperparameters(
    cfg: &GpConfig,
    x: &[f64],
    y: &[f64],
    n: usize,
    n_in: usize,
) -> Result<Hyperparameters> {
    let spread = |d| input_std(x, n, n_in, d).unwrap_or(1.0);
    let lengthscales = match &cfg.lengthscales {
        Some(l) => l.clone(),
        None if cfg.kernel == KernelKind::Se => {
            let ss: f64 = (0..n_in).map(|d| spread(d).powi(2)).sum();
            vec![(ss / n_in as f64).sqrt()]
        }
        None => (0..n_in).map(spread).collect(),
    };
    with_lengthscales(cfg, y, n, n_in, &lengthscales)
}

/// [`initial_hyperparameters`] written into `out`, without allocating, for
/// hyperparameters `out` of the same configuration (same kernel and input dimension;
/// online learning restarts from data-driven values inside the control loop). Returns
/// `false`, leaving `out` unchanged, if `out` has another shape or a value is invalid.
pub fn initial_hyperparameters_into(
    cfg: &GpConfig,
    x: &[f64],
    y: &[f64],
    n: usize,
    n_in: usize,
    out: &mut Hyperparameters,
) -> bool {
    let nl = match cfg.kernel {
        KernelKind::SeArd => n_in,
        KernelKind::Se => 1,
    };
    if out.n_in != n_in || out.log_lengthscales.len() != nl {
        return false;
    }
    if let Some(l) = &cfg.lengthscales
        && !(l.len() == 1 || l.len() == n_in)
    {
        return false;
    }
    let (signal, noise) = variances(cfg, y, n);
    let floor = cfg.noise_floor;
    let ok = |v: f64| v > 0.0 && v.is_finite();
    if !(ok(signal) && ok(noise) && floor >= 0.0 && floor.is_finite()) {
        return false;
    }
    for (d, o) in out.log_lengthscales.iter_mut().enumerate() {
        let l = match (&cfg.lengthscales, cfg.kernel) {
            (Some(l), _) => l[if l.len() == 1 { 0 } else { d }],
            (None, KernelKind::Se) => data_lengthscale_rms(x, n, n_in),
            (None, KernelKind::SeArd) => data_lengthscale(x, n, n_in, d),
        };
        *o = l.ln();
    }
    // As `Hyperparameters::new`.
    let excess = if noise > floor {
        noise - floor
    } else {
        1e-3 * floor
    };
    out.kind = cfg.kernel;
    out.log_signal = 0.5 * signal.ln();
    out.log_noise_excess = 0.5 * excess.ln();
    out.noise_floor = floor;
    true
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn in_place_initialisation_matches() {
        let (n, d) = (12, 3);
        let x: Vec<f64> = (0..n * d).map(|i| ((i * 7) % 11) as f64 * 0.3).collect();
        let y: Vec<f64> = (0..n).map(|i| (i as f64).sin()).collect();
        for cfg in [
            GpConfig::default(),
            GpConfig {
                kernel: KernelKind::Se,
                ..GpConfig::default()
            },
            GpConfig {
                lengthscales: Some(vec![0.5, 1.0, 2.0]),
                signal_variance: Some(3.0),
                noise_floor: 1e-3,
                ..GpConfig::default()
            },
            GpConfig {
                kernel: KernelKind::Se,
                lengthscales: Some(vec![0.7]),
                noise_variance: Some(1e-4),
                noise_floor: 1e-3,
                ..GpConfig::default()
            },
        ] {
            for m in [0, 1, n] {
                let expect = initial_hyperparameters(&cfg, &x, &y, m, d).unwrap();
                let mut out = initial_hyperparameters(&cfg, &[], &[], 0, d).unwrap();
                out.log_signal = 9.0;
                assert!(initial_hyperparameters_into(&cfg, &x, &y, m, d, &mut out));
                assert_eq!(out, expect, "{cfg:?} n = {m}");
            }
        }
        let mut other = initial_hyperparameters(&GpConfig::default(), &[], &[], 0, 2).unwrap();
        assert!(!initial_hyperparameters_into(
            &GpConfig::default(),
            &x,
            &y,
            n,
            d,
            &mut other
        ));
    }
}
