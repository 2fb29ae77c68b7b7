//! Initial hyperparameters: the configured values where given, otherwise values chosen
//! from the training data (after normalisation and minus the prior mean).
//!
//! Unset values are chosen as: lengthscale `l_d = std(x_d) sqrt(D)` (so that the typical
//! scaled squared distance between two points is about 2 in any dimension; `1` for a
//! constant input), `sf^2 = mean(y^2)` (the GP is zero-mean around the prior), and
//! `sn^2 = sf^2 / 4` (Snelson's initialisation, `ALGORITHMS.md` section 5), at least the
//! noise floor. Without data the defaults are `l = 1`, `sf^2 = 1`, `sn^2 = 0.1`.

use crate::config::GpConfig;
use crate::error::Result;
use crate::kernel::{Hyperparameters, KernelKind};

/// Whether the configuration leaves any hyperparameter to be chosen from data.
pub fn needs_data(cfg: &GpConfig) -> bool {
    cfg.lengthscales.is_none() || cfg.signal_variance.is_none() || cfg.noise_variance.is_none()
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
        None => {
            let mut ls = vec![1.0; n_in];
            if n >= 2 {
                for (d, l) in ls.iter_mut().enumerate() {
                    let mean = (0..n).map(|i| x[i * n_in + d]).sum::<f64>() / n as f64;
                    let var = (0..n)
                        .map(|i| (x[i * n_in + d] - mean).powi(2))
                        .sum::<f64>()
                        / (n - 1) as f64;
                    if var > 1e-24 {
                        *l = var.sqrt() * (n_in as f64).sqrt();
                    }
                }
            }
            if cfg.kernel == KernelKind::Se {
                let rms = (ls.iter().map(|l| l * l).sum::<f64>() / n_in as f64).sqrt();
                vec![rms]
            } else {
                ls
            }
        }
    };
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
    Hyperparameters::new(
        cfg.kernel,
        n_in,
        &lengthscales,
        signal,
        noise,
        cfg.noise_floor,
    )
}
