//! Receptive-field kernels as functions of the squared distance `q = (x-c)^T D (x-c)`.

use crate::config::Kernel;

/// Activation `w(q)` and its first two derivatives with respect to `q`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Activation {
    pub w: f64,
    pub dwdq: f64,
    pub ddwdqdq: f64,
}

impl Kernel {
    /// Activation only (prediction path).
    #[inline]
    pub(crate) fn weight(self, q: f64) -> f64 {
        match self {
            // (3.6)
            Kernel::Gaussian => (-0.5 * q).exp(),
            Kernel::Bisquare => {
                let t = 1.0 - 0.25 * q;
                if t < 0.0 { 0.0 } else { t * t }
            }
        }
    }

    /// A squared distance at or beyond which the activation cannot exceed `threshold`
    /// (slightly conservative, so that skipping `q >= q_limit` never changes a result).
    pub(crate) fn q_limit(self, threshold: f64) -> f64 {
        if threshold <= 0.0 {
            return f64::INFINITY;
        }
        let q = match self {
            Kernel::Gaussian => -2.0 * threshold.ln(),
            Kernel::Bisquare => 4.0 * (1.0 - threshold.sqrt()),
        };
        q * (1.0 + 1e-9) + 1e-9
    }

    /// Activation with `dw/dq` (Jacobian path).
    #[inline]
    pub(crate) fn weight_slope(self, q: f64) -> (f64, f64) {
        let a = self.eval(q);
        (a.w, a.dwdq)
    }

    /// Activation with first and second derivatives (update path).
    #[inline]
    pub(crate) fn eval(self, q: f64) -> Activation {
        match self {
            Kernel::Gaussian => {
                let w = (-0.5 * q).exp();
                Activation {
                    w,
                    dwdq: -0.5 * w,
                    ddwdqdq: 0.25 * w,
                }
            }
            Kernel::Bisquare => {
                let t = 1.0 - 0.25 * q;
                if t < 0.0 {
                    Activation {
                        w: 0.0,
                        dwdq: 0.0,
                        ddwdqdq: 0.0,
                    }
                } else {
                    Activation {
                        w: t * t,
                        dwdq: -0.5 * t,
                        ddwdqdq: 0.125,
                    }
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn derivatives_match_finite_differences() {
        for k in [Kernel::Gaussian, Kernel::Bisquare] {
            for q in [0.1, 1.0, 2.5] {
                let h = 1e-6;
                let a = k.eval(q);
                let d1 = (k.weight(q + h) - k.weight(q - h)) / (2.0 * h);
                let d2 = (k.eval(q + h).dwdq - k.eval(q - h).dwdq) / (2.0 * h);
                assert!((a.dwdq - d1).abs() < 1e-7, "{k:?} {q}");
                assert!((a.ddwdqdq - d2).abs() < 1e-6, "{k:?} {q}");
                assert_eq!(a.w, k.weight(q));
            }
        }
        assert_eq!(Kernel::Bisquare.weight(4.5), 0.0);
        for k in [Kernel::Gaussian, Kernel::Bisquare] {
            for t in [1e-3, 0.1, 0.5] {
                let q = k.q_limit(t);
                assert!(k.weight(q) <= t && k.weight(q * 0.999) > t, "{k:?} {t}");
            }
        }
    }
}
