//! The exact GP log marginal likelihood (evidence) and its gradient with respect to the
//! log-hyperparameters, for hyperparameter learning (thesis 3.2.3 and 5.3).
//!
//! With `K_y = K + sn^2 I = L L^T` and `alpha = K_y^{-1} y` (3.13),
//! `log p(y | X, theta) = -1/2 y^T alpha - sum_i log L_ii - n/2 log 2 pi` (from (3.10)),
//! and with `W = alpha alpha^T - K_y^{-1}`, `d log p / d theta_j = 1/2 tr(W dK_y/d theta_j)`:
//!
//! - `d / d log sf = sum_ik W_ik K_ik`;
//! - `d / d log l_d = sum_{i<k} W_ik K_ik (x_id - x_kd)^2 / l_d^2` (summed over `d` for the
//!   isotropic kernel): `O(n^2 D)` work and no `n x n x D` tensor;
//! - `d / d t_n = exp(2 t_n) tr W` (noise variance `floor + exp(2 t_n)`).
//!
//! Everything lives in an [`EvidenceWorkspace`] sized once, so evaluations do not allocate.

use crate::cholesky;
use crate::error::{GpError, Result};
use crate::kernel::{Hyperparameters, KernelKind, SeKernel};
use crate::linalg;

/// `ln(2 pi)`.
pub(crate) const LN_2PI: f64 = 1.837_877_066_409_345_5;

/// Scratch memory for evidence evaluations on up to `capacity` points.
#[derive(Debug, Clone)]
pub struct EvidenceWorkspace {
    capacity: usize,
    kernel: SeKernel,
    k: Vec<f64>,
    l: Vec<f64>,
    w: Vec<f64>,
    alpha: Vec<f64>,
    grad_ls: Vec<f64>,
}

impl EvidenceWorkspace {
    /// A workspace for data sets of at most `capacity` points of dimension `n_in`.
    pub fn new(capacity: usize, n_in: usize) -> Self {
        Self {
            capacity,
            kernel: SeKernel {
                signal_variance: 1.0,
                inv_sq_lengthscales: vec![1.0; n_in],
            },
            k: vec![0.0; capacity * capacity],
            l: vec![0.0; capacity * capacity],
            w: vec![0.0; capacity * capacity],
            alpha: vec![0.0; capacity],
            grad_ls: vec![0.0; n_in],
        }
    }

    /// Negative log marginal likelihood of the first `n` points of the row-major inputs
    /// `x` (`n x D`) with targets `y` (already minus the prior mean), and, if `grad` is
    /// given, its gradient with respect to [`Hyperparameters::to_params`].
    ///
    /// Fails with [`GpError::NotPositiveDefinite`] if `K_y` cannot be factorised.
    pub fn nlml(
        &mut self,
        hp: &Hyperparameters,
        x: &[f64],
        y: &[f64],
        n: usize,
        grad: Option<&mut [f64]>,
    ) -> Result<f64> {
        assert!(n <= self.capacity, "evidence workspace too small");
        let ld = self.capacity;
        let d = hp.n_in;
        self.kernel.set_from(hp);
        let sf2 = self.kernel.diag();
        let sn2 = hp.noise_variance();
        for j in 0..n {
            let xj = &x[j * d..(j + 1) * d];
            self.k[j + j * ld] = sf2;
            for i in j + 1..n {
                let v = self.kernel.eval(&x[i * d..(i + 1) * d], xj);
                self.k[i + j * ld] = v;
                self.k[j + i * ld] = v;
            }
        }
        for j in 0..n {
            for i in j..n {
                self.l[i + j * ld] = self.k[i + j * ld];
            }
            self.l[j + j * ld] += sn2;
        }
        if !cholesky::factor(&mut self.l, ld, n) {
            return Err(GpError::NotPositiveDefinite("K + sn^2 I"));
        }
        let alpha = &mut self.alpha[..n];
        alpha.copy_from_slice(&y[..n]);
        cholesky::solve_lower(&self.l, ld, n, alpha);
        cholesky::solve_lower_transpose(&self.l, ld, n, alpha);
        let mut log_det_half = 0.0;
        for i in 0..n {
            log_det_half += self.l[i + i * ld].ln();
        }
        // (3.10): -log p = 1/2 y^T K_y^{-1} y + 1/2 log|K_y| + n/2 log 2 pi
        let value = 0.5 * linalg::dot(&y[..n], alpha) + log_det_half + 0.5 * n as f64 * LN_2PI;
        let Some(grad) = grad else {
            return Ok(value);
        };
        cholesky::inverse(&self.l, ld, n, &mut self.w, ld);
        for j in 0..n {
            let aj = self.alpha[j];
            for i in 0..n {
                let idx = i + j * ld;
                self.w[idx] = self.alpha[i] * aj - self.w[idx];
            }
        }
        let mut g_sf = 0.0;
        let mut trace_w = 0.0;
        self.grad_ls.fill(0.0);
        for k in 0..n {
            let xk = &x[k * d..(k + 1) * d];
            trace_w += self.w[k + k * ld];
            g_sf += self.w[k + k * ld] * self.k[k + k * ld];
            for i in k + 1..n {
                let a = self.w[i + k * ld] * self.k[i + k * ld];
                g_sf += 2.0 * a;
                let xi = &x[i * d..(i + 1) * d];
                for ((g, (p, q)), w) in self
                    .grad_ls
                    .iter_mut()
                    .zip(xi.iter().zip(xk))
                    .zip(&self.kernel.inv_sq_lengthscales)
                {
                    let t = p - q;
                    *g += a * t * t * w;
                }
            }
        }
        grad[0] = -g_sf;
        match hp.kind {
            KernelKind::SeArd => {
                for (g, &v) in grad[1..=d].iter_mut().zip(&self.grad_ls) {
                    *g = -v;
                }
            }
            KernelKind::Se => grad[1] = -self.grad_ls.iter().sum::<f64>(),
        }
        grad[hp.n_params() - 1] = -hp.noise_excess() * trace_w;
        Ok(value)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn data(n: usize, d: usize) -> (Vec<f64>, Vec<f64>) {
        let mut s = 12345u64;
        let mut next = || {
            s = s
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (s >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
        };
        let x: Vec<f64> = (0..n * d).map(|_| next()).collect();
        let y: Vec<f64> = (0..n)
            .map(|i| (2.0 * x[i * d]).sin() + 0.1 * next())
            .collect();
        (x, y)
    }

    fn check_gradient(kind: KernelKind, floor: f64) {
        let (n, d) = (25, 3);
        let (x, y) = data(n, d);
        let hp = Hyperparameters::new(
            kind,
            d,
            &[0.8, 1.3, 0.5][..if kind == KernelKind::Se { 1 } else { 3 }],
            1.2,
            0.05,
            floor,
        )
        .unwrap();
        let mut ws = EvidenceWorkspace::new(30, d);
        let np = hp.n_params();
        let mut g = vec![0.0; np];
        let mut p = vec![0.0; np];
        hp.to_params(&mut p);
        ws.nlml(&hp, &x, &y, n, Some(&mut g)).unwrap();
        for j in 0..np {
            let h = 1e-5;
            let mut hp2 = hp.clone();
            let mut q = p.clone();
            q[j] += h;
            hp2.set_params(&q);
            let fp = ws.nlml(&hp2, &x, &y, n, None).unwrap();
            q[j] -= 2.0 * h;
            hp2.set_params(&q);
            let fm = ws.nlml(&hp2, &x, &y, n, None).unwrap();
            let fd = (fp - fm) / (2.0 * h);
            assert!(
                (fd - g[j]).abs() < 1e-6 * (1.0 + fd.abs()),
                "param {j}: analytic {} vs fd {fd}",
                g[j]
            );
        }
    }

    #[test]
    fn gradient_matches_finite_differences_ard() {
        check_gradient(KernelKind::SeArd, 0.0);
        check_gradient(KernelKind::SeArd, 0.01);
    }

    #[test]
    fn gradient_matches_finite_differences_isotropic() {
        check_gradient(KernelKind::Se, 0.0);
    }

    #[test]
    fn value_matches_direct_formula() {
        // n = 1: -log N(y | 0, sf^2 + sn^2).
        let hp = Hyperparameters::new(KernelKind::SeArd, 1, &[1.0], 2.0, 0.5, 0.0).unwrap();
        let mut ws = EvidenceWorkspace::new(1, 1);
        let v = ws.nlml(&hp, &[0.3], &[1.1], 1, None).unwrap();
        let s2: f64 = 2.5;
        let expect = 0.5 * 1.1 * 1.1 / s2 + 0.5 * s2.ln() + 0.5 * LN_2PI;
        assert!((v - expect).abs() < 1e-14);
    }
}
