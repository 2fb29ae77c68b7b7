//! The squared-exponential kernel with automatic relevance determination (SE-ARD),
//! thesis (3.11), and its log-hyperparameters.
//!
//! `k(x, x') = sf^2 exp(-1/2 sum_d (x_d - x'_d)^2 / l_d^2)`. The thesis writes the
//! isotropic form `theta_1 exp(-theta_2 ||x - x'||^2)` (3.11), i.e. `theta_1 = sf^2`,
//! `theta_2 = 1 / (2 l^2)`: [`KernelKind::Se`] is that special case (one lengthscale).
//!
//! The optimisers work on the unconstrained parameter vector
//! `theta = (log sf, log l_1 .. log l_L, t_n)` with `L = D` (ARD) or `L = 1` (SE), where
//! the noise variance is `sn^2 = noise_floor + exp(2 t_n)`: the noise can never fall
//! below the floor (the known failure of learned noise collapsing to zero), and for a
//! zero floor `t_n = log sn` as usual.

use serde::{Deserialize, Serialize};

use crate::error::{GpError, Result};

/// Which form of the squared-exponential kernel (config key `kernel`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub enum KernelKind {
    /// One lengthscale per input dimension (`"se-ard"`, the default).
    #[default]
    #[serde(rename = "se-ard")]
    SeArd,
    /// One lengthscale shared by all input dimensions (`"se"`, isotropic (3.11)).
    #[serde(rename = "se")]
    Se,
}

/// Hyperparameters of the SE(-ARD) kernel plus the Gaussian noise, in log form.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Hyperparameters {
    /// ARD or isotropic.
    pub kind: KernelKind,
    /// Input dimension `D`.
    pub n_in: usize,
    /// `log sf` (signal standard deviation).
    pub log_signal: f64,
    /// `log l_d`: `D` entries (ARD) or one (SE).
    pub log_lengthscales: Vec<f64>,
    /// `t_n` with noise variance `noise_floor + exp(2 t_n)`.
    pub log_noise_excess: f64,
    /// Lower bound of the noise variance.
    pub noise_floor: f64,
}

impl Hyperparameters {
    /// Builds hyperparameters from natural values.
    ///
    /// `lengthscales` has one entry (used for every dimension) or `n_in` entries; for
    /// [`KernelKind::Se`] it must have one entry or `n_in` equal ones. A
    /// `noise_variance` not above `noise_floor` is raised to `1.001 * noise_floor`.
    pub fn new(
        kind: KernelKind,
        n_in: usize,
        lengthscales: &[f64],
        signal_variance: f64,
        noise_variance: f64,
        noise_floor: f64,
    ) -> Result<Self> {
        if n_in == 0 {
            return Err(GpError::InvalidConfig {
                field: "n_in",
                reason: "the input dimension must be at least 1".into(),
            });
        }
        let bad = |field: &'static str, v: f64| GpError::InvalidConfig {
            field,
            reason: format!("must be positive and finite, got {v}"),
        };
        for &l in lengthscales {
            if !(l > 0.0 && l.is_finite()) {
                return Err(bad("lengthscales", l));
            }
        }
        if !(signal_variance > 0.0 && signal_variance.is_finite()) {
            return Err(bad("signal_variance", signal_variance));
        }
        if !(noise_variance > 0.0 && noise_variance.is_finite()) {
            return Err(bad("noise_variance", noise_variance));
        }
        if !(noise_floor >= 0.0 && noise_floor.is_finite()) {
            return Err(GpError::InvalidConfig {
                field: "noise_floor",
                reason: format!("must be non-negative and finite, got {noise_floor}"),
            });
        }
        let log_lengthscales = match (kind, lengthscales.len()) {
            (_, 0) => {
                return Err(GpError::InvalidConfig {
                    field: "lengthscales",
                    reason: "needs at least one value".into(),
                });
            }
            (KernelKind::SeArd, 1) => vec![lengthscales[0].ln(); n_in],
            (KernelKind::SeArd, n) if n == n_in => lengthscales.iter().map(|l| l.ln()).collect(),
            (KernelKind::Se, 1) => vec![lengthscales[0].ln()],
            (KernelKind::Se, n)
                if n == n_in && lengthscales.iter().all(|&l| l == lengthscales[0]) =>
            {
                vec![lengthscales[0].ln()]
            }
            (_, n) => {
                return Err(GpError::InvalidConfig {
                    field: "lengthscales",
                    reason: format!(
                        "has {n} values; expected 1{}",
                        if kind == KernelKind::SeArd {
                            format!(" or {n_in}")
                        } else {
                            " (kernel \"se\" is isotropic)".to_string()
                        }
                    ),
                });
            }
        };
        let excess = if noise_variance > noise_floor {
            noise_variance - noise_floor
        } else {
            1e-3 * noise_floor
        };
        Ok(Self {
            kind,
            n_in,
            log_signal: 0.5 * signal_variance.ln(),
            log_lengthscales,
            log_noise_excess: 0.5 * excess.ln(),
            noise_floor,
        })
    }

    /// Overwrites `self` with `other` reusing the lengthscale buffer (no allocation when
    /// both have the same number of lengthscales; `derive(Clone)`'s `clone_from` would
    /// allocate).
    pub fn assign(&mut self, other: &Self) {
        self.kind = other.kind;
        self.n_in = other.n_in;
        self.log_signal = other.log_signal;
        self.log_lengthscales.clone_from(&other.log_lengthscales);
        self.log_noise_excess = other.log_noise_excess;
        self.noise_floor = other.noise_floor;
    }

    /// Number of optimisable parameters: `L + 2`.
    pub fn n_params(&self) -> usize {
        self.log_lengthscales.len() + 2
    }

    /// Writes `(log sf, log l.., t_n)` into `out` (length [`Self::n_params`]).
    pub fn to_params(&self, out: &mut [f64]) {
        let nl = self.log_lengthscales.len();
        out[0] = self.log_signal;
        out[1..=nl].copy_from_slice(&self.log_lengthscales);
        out[nl + 1] = self.log_noise_excess;
    }

    /// Reads `(log sf, log l.., t_n)` from `p` (length [`Self::n_params`]).
    pub fn set_params(&mut self, p: &[f64]) {
        let nl = self.log_lengthscales.len();
        self.log_signal = p[0];
        self.log_lengthscales.copy_from_slice(&p[1..=nl]);
        self.log_noise_excess = p[nl + 1];
    }

    /// `sf^2`.
    pub fn signal_variance(&self) -> f64 {
        (2.0 * self.log_signal).exp()
    }

    /// `sn^2 = noise_floor + exp(2 t_n)`.
    pub fn noise_variance(&self) -> f64 {
        self.noise_floor + self.noise_excess()
    }

    /// `exp(2 t_n)`, the part of the noise variance above the floor.
    pub fn noise_excess(&self) -> f64 {
        (2.0 * self.log_noise_excess).exp()
    }

    /// Lengthscale of input dimension `d`.
    pub fn lengthscale(&self, d: usize) -> f64 {
        match self.kind {
            KernelKind::SeArd => self.log_lengthscales[d].exp(),
            KernelKind::Se => self.log_lengthscales[0].exp(),
        }
    }

    /// All `D` lengthscales.
    pub fn lengthscales(&self) -> Vec<f64> {
        (0..self.n_in).map(|d| self.lengthscale(d)).collect()
    }

    /// Whether every value is finite.
    pub fn is_finite(&self) -> bool {
        self.log_signal.is_finite()
            && self.log_noise_excess.is_finite()
            && self.log_lengthscales.iter().all(|v| v.is_finite())
    }

    /// The kernel these hyperparameters define.
    pub fn kernel(&self) -> SeKernel {
        let mut k = SeKernel {
            signal_variance: 1.0,
            inv_sq_lengthscales: vec![1.0; self.n_in],
        };
        k.set_from(self);
        k
    }
}

/// The evaluated SE-ARD kernel (3.11): `sf^2` and `1 / l_d^2` for every dimension.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct SeKernel {
    /// `sf^2`.
    pub signal_variance: f64,
    /// `1 / l_d^2`, `D` entries (equal for the isotropic kernel).
    pub inv_sq_lengthscales: Vec<f64>,
}

impl SeKernel {
    /// Overwrites this kernel with `hp` without allocating (same `D`).
    pub fn set_from(&mut self, hp: &Hyperparameters) {
        self.signal_variance = hp.signal_variance();
        for d in 0..hp.n_in {
            let l = hp.lengthscale(d);
            self.inv_sq_lengthscales[d] = 1.0 / (l * l);
        }
    }

    /// Input dimension `D`.
    pub fn n_in(&self) -> usize {
        self.inv_sq_lengthscales.len()
    }

    /// Scaled squared distance `sum_d (a_d - b_d)^2 / l_d^2`.
    #[inline]
    pub fn sq_dist(&self, a: &[f64], b: &[f64]) -> f64 {
        let mut s = 0.0;
        for ((x, y), w) in a.iter().zip(b).zip(&self.inv_sq_lengthscales) {
            let t = x - y;
            s += t * t * w;
        }
        s
    }

    /// `k(a, b)`, (3.11).
    #[inline]
    pub fn eval(&self, a: &[f64], b: &[f64]) -> f64 {
        self.signal_variance * (-0.5 * self.sq_dist(a, b)).exp()
    }

    /// `k(x, x) = sf^2`.
    #[inline]
    pub fn diag(&self) -> f64 {
        self.signal_variance
    }

    /// `out[i] = k(points_i, x)` for the first `n` rows of the row-major `points`.
    pub fn cross(&self, points: &[f64], n: usize, x: &[f64], out: &mut [f64]) {
        let d = self.n_in();
        for (i, o) in out[..n].iter_mut().enumerate() {
            *o = self.eval(&points[i * d..(i + 1) * d], x);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn isotropic_matches_thesis_form() {
        // (3.11): theta_1 exp(-theta_2 ||x - x'||^2) with theta_1 = sf^2, theta_2 = 1/(2 l^2).
        let hp = Hyperparameters::new(KernelKind::Se, 3, &[0.7], 2.0, 0.1, 0.0).unwrap();
        let k = hp.kernel();
        let (a, b) = ([0.1, -0.4, 0.9], [0.5, 0.2, -0.3]);
        let r2: f64 = a.iter().zip(&b).map(|(x, y)| (x - y) * (x - y)).sum();
        let expect = 2.0 * (-r2 / (2.0 * 0.49)).exp();
        assert!((k.eval(&a, &b) - expect).abs() < 1e-14);
        assert_eq!(hp.n_params(), 3);
        assert!((hp.noise_variance() - 0.1).abs() < 1e-15);
    }

    #[test]
    fn params_round_trip_and_floor() {
        let mut hp =
            Hyperparameters::new(KernelKind::SeArd, 2, &[1.0, 2.0], 1.5, 0.01, 1e-3).unwrap();
        let mut p = vec![0.0; hp.n_params()];
        hp.to_params(&mut p);
        assert!((hp.noise_variance() - 0.01).abs() < 1e-15);
        p[3] = -50.0; // noise excess collapses: the floor remains
        hp.set_params(&p);
        assert!(hp.noise_variance() >= 1e-3);
        assert!((hp.lengthscale(1) - 2.0).abs() < 1e-14);
    }

    #[test]
    fn bad_values_are_rejected() {
        assert!(Hyperparameters::new(KernelKind::SeArd, 2, &[1.0, -1.0], 1.0, 0.1, 0.0).is_err());
        assert!(Hyperparameters::new(KernelKind::SeArd, 2, &[1.0; 3], 1.0, 0.1, 0.0).is_err());
        assert!(Hyperparameters::new(KernelKind::Se, 2, &[1.0, 2.0], 1.0, 0.1, 0.0).is_err());
        assert!(Hyperparameters::new(KernelKind::Se, 2, &[1.0], f64::NAN, 0.1, 0.0).is_err());
    }
}
