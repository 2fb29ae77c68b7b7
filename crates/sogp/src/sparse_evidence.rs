//! Sparse GP likelihoods with inducing inputs `Z` (`M` points): FITC (SPGP, thesis
//! 3.2.4, (3.14)-(3.15)), and the DTC / VFE (Titsias) objectives, with gradients with
//! respect to the log-hyperparameters and to `Z`, in the stable Cholesky form of
//! `docs/algorithms.md`, "Evidence and its gradient", `O(N M^2 + N M D)`.
//!
//! With `K_M = k(Z, Z) + jitter sf^2 I = L L^T`, `U = K_NM`, `Q = U K_M^{-1} U^T`,
//! `y ~ N(0, Q + Gamma)`, `Gamma = diag(s (k_nn - q_nn) + sn^2)` where `s = 1` for FITC
//! (the `lambda_n` of (3.14) use `k(x_n, x_n)`, see the thesis' typo) and `s = 0` for
//! DTC and VFE; VFE adds `1 / (2 sn^2) sum_n (k_nn - q_nn)` to the negative log likelihood.
//!
//! Stable form: `V = L^{-1} U^T`, `g_n = 1 + s (k_nn - ||V_n||^2) / sn^2`,
//! `Vb = V diag(g)^{-1/2}`, `yb = y / sqrt(g)`, `L_A = chol(sn^2 I + Vb Vb^T)`,
//! `beta = L_A^{-1} Vb yb`,
//! `NLML = sum log diag L_A + (N - M)/2 log sn^2 + (yb^T yb - beta^T beta) / (2 sn^2)
//!         + 1/2 sum log g + N/2 log 2 pi [+ VFE term]`.
//!
//! Gradient: with `Sigma = Q + Gamma`, `R = Sigma^{-1} - Sigma^{-1} y y^T Sigma^{-1}`,
//! `dNLML = 1/2 tr(R dSigma) [+ d VFE term]`, which reduces to
//! `tr(P dU) - 1/2 tr(S dK_M) + sum_n c_n dk_nn / 2 + c_s dsn^2` with `B = K_M^{-1} U^T`,
//! `Rt = R - diag(s R_nn + v / sn^2)` (`v = 1` for VFE), `P = B Rt`, `S = P B^T`,
//! `c_n = s R_nn + v / sn^2`, `c_s = 1/2 tr R - v / (2 sn^4) sum_n (k_nn - q_nn)`; the
//! kernel derivatives then give every parameter in `O(N M D)`. Nothing `N x N` is formed.

use serde::{Deserialize, Serialize};

use crate::error::{GpError, Result};
use crate::evidence::LN_2PI;
use crate::kernel::{Hyperparameters, KernelKind, SeKernel};
use crate::linalg;

/// Which sparse objective.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub enum SparseObjective {
    /// Fully independent training conditional (SPGP, Snelson and Ghahramani 2006).
    #[serde(rename = "fitc")]
    Fitc,
    /// Variational free energy (Titsias 2009): DTC plus the trace term.
    #[default]
    #[serde(rename = "vfe")]
    Vfe,
    /// Deterministic training conditional (projected process).
    #[serde(rename = "dtc")]
    Dtc,
}

impl SparseObjective {
    fn flags(self) -> (f64, f64) {
        match self {
            SparseObjective::Fitc => (1.0, 0.0),
            SparseObjective::Vfe => (0.0, 1.0),
            SparseObjective::Dtc => (0.0, 0.0),
        }
    }
}

/// Scratch memory for sparse likelihood evaluations on up to `n_max` points with up to
/// `m_max` inducing inputs.
#[derive(Debug, Clone)]
pub struct SparseWorkspace {
    n_max: usize,
    m_max: usize,
    kernel: SeKernel,
    /// `K_M` (kept), its factor `L`, `A_w` and its factor, `S`.
    km: Vec<f64>,
    l: Vec<f64>,
    la: Vec<f64>,
    s: Vec<f64>,
    /// `M x N`: `U^T`, `V` then `B`, `Vb` then `W_b`, `B Sigma^{-1}` then `P`.
    u: Vec<f64>,
    v: Vec<f64>,
    wb: Vec<f64>,
    p: Vec<f64>,
    g: Vec<f64>,
    yb: Vec<f64>,
    beta_n: Vec<f64>,
    r_nn: Vec<f64>,
    beta_a: Vec<f64>,
    b_beta: Vec<f64>,
    grad_ls: Vec<f64>,
}

impl SparseWorkspace {
    /// A workspace for `n_max` points, `m_max` inducing inputs, dimension `n_in`.
    pub fn new(n_max: usize, m_max: usize, n_in: usize) -> Self {
        let mm = m_max * m_max;
        let mn = m_max * n_max;
        Self {
            n_max,
            m_max,
            kernel: SeKernel {
                signal_variance: 1.0,
                inv_sq_lengthscales: vec![1.0; n_in],
            },
            km: vec![0.0; mm],
            l: vec![0.0; mm],
            la: vec![0.0; mm],
            s: vec![0.0; mm],
            u: vec![0.0; mn],
            v: vec![0.0; mn],
            wb: vec![0.0; mn],
            p: vec![0.0; mn],
            g: vec![0.0; n_max],
            yb: vec![0.0; n_max],
            beta_n: vec![0.0; n_max],
            r_nn: vec![0.0; n_max],
            beta_a: vec![0.0; m_max],
            b_beta: vec![0.0; m_max],
            grad_ls: vec![0.0; n_in],
        }
    }

    /// Largest number of points.
    pub fn n_max(&self) -> usize {
        self.n_max
    }

    /// Largest number of inducing inputs.
    pub fn m_max(&self) -> usize {
        self.m_max
    }

    /// Negative log likelihood (`objective`) of the first `n` row-major points `x` with
    /// targets `y` (minus the prior mean) given `m` row-major inducing inputs `z`; with
    /// `grad_theta` its gradient with respect to [`Hyperparameters::to_params`], with
    /// `grad_z` with respect to `z` (row-major, `m x D`).
    #[allow(clippy::too_many_arguments)]
    pub fn nlml(
        &mut self,
        objective: SparseObjective,
        hp: &Hyperparameters,
        z: &[f64],
        m: usize,
        x: &[f64],
        y: &[f64],
        n: usize,
        jitter: f64,
        grad_theta: Option<&mut [f64]>,
        grad_z: Option<&mut [f64]>,
    ) -> Result<f64> {
        assert!(
            n <= self.n_max && m <= self.m_max,
            "sparse workspace too small"
        );
        let (s_flag, v_flag) = objective.flags();
        let d = hp.n_in;
        let ld = self.m_max;
        self.kernel.set_from(hp);
        let sf2 = self.kernel.diag();
        let sn2 = hp.noise_variance();
        // K_M and L.
        for j in 0..m {
            let zj = &z[j * d..(j + 1) * d];
            self.km[j + j * ld] = sf2 * (1.0 + jitter);
            for i in j + 1..m {
                let k = self.kernel.eval(&z[i * d..(i + 1) * d], zj);
                self.km[i + j * ld] = k;
                self.km[j + i * ld] = k;
            }
        }
        for j in 0..m {
            for i in j..m {
                self.l[i + j * ld] = self.km[i + j * ld];
            }
        }
        if !linalg::cholesky(&mut self.l, ld, m) {
            return Err(GpError::NotPositiveDefinite("K_M + jitter"));
        }
        // U^T, V = L^{-1} U^T, g, Vb, yb.
        let mut sum_resid = 0.0; // sum_n (k_nn - q_nn)
        for t in 0..n {
            let xt = &x[t * d..(t + 1) * d];
            let col = t * ld;
            for i in 0..m {
                let k = self.kernel.eval(&z[i * d..(i + 1) * d], xt);
                self.u[col + i] = k;
                self.v[col + i] = k;
            }
            linalg::solve_lower(&self.l, ld, m, &mut self.v[col..col + m]);
            let qnn = linalg::dot(&self.v[col..col + m], &self.v[col..col + m]);
            let resid = (sf2 - qnn).max(0.0);
            sum_resid += resid;
            let g = 1.0 + s_flag * resid / sn2;
            self.g[t] = g;
            let sg = g.sqrt();
            self.yb[t] = y[t] / sg;
            for i in 0..m {
                self.wb[col + i] = self.v[col + i] / sg;
            }
        }
        // A_w = sn^2 I + Vb Vb^T, L_A.
        for j in 0..m {
            self.la[j * ld..j * ld + m].fill(0.0);
            self.la[j + j * ld] = sn2;
        }
        for t in 0..n {
            let col = t * ld;
            for j in 0..m {
                let vj = self.wb[col + j];
                for i in j..m {
                    self.la[i + j * ld] += self.wb[col + i] * vj;
                }
            }
        }
        if !linalg::cholesky(&mut self.la, ld, m) {
            return Err(GpError::NotPositiveDefinite("sn^2 I + Vb Vb^T"));
        }
        // W_b = L_A^{-1} Vb; beta = W_b yb.
        self.beta_a[..m].fill(0.0);
        for t in 0..n {
            let col = t * ld;
            linalg::solve_lower(&self.la, ld, m, &mut self.wb[col..col + m]);
            let ybt = self.yb[t];
            for i in 0..m {
                self.beta_a[i] += self.wb[col + i] * ybt;
            }
        }
        let mut value = 0.0;
        for i in 0..m {
            value += self.la[i + i * ld].ln();
        }
        let ybyb = linalg::dot(&self.yb[..n], &self.yb[..n]);
        let bb = linalg::dot(&self.beta_a[..m], &self.beta_a[..m]);
        let sum_log_g: f64 = self.g[..n].iter().map(|g| g.ln()).sum();
        value += 0.5 * (n as f64 - m as f64) * sn2.ln()
            + (ybyb - bb) / (2.0 * sn2)
            + 0.5 * sum_log_g
            + 0.5 * n as f64 * LN_2PI
            + v_flag * sum_resid / (2.0 * sn2);
        if grad_theta.is_none() && grad_z.is_none() {
            return Ok(value);
        }
        // beta_n = (Sigma^{-1} y)_n, R_nn, and B Sigma^{-1} = L^{-T} L_A^{-T} W_b D_g^{-1/2}.
        let mut trace_r = 0.0;
        for t in 0..n {
            let col = t * ld;
            let wcol = &self.wb[col..col + m];
            let sg = self.g[t].sqrt();
            let bn = (self.yb[t] - linalg::dot(wcol, &self.beta_a[..m])) / (sn2 * sg);
            let sinv = (1.0 - linalg::dot(wcol, wcol)) / (sn2 * self.g[t]);
            self.beta_n[t] = bn;
            self.r_nn[t] = sinv - bn * bn;
            trace_r += self.r_nn[t];
            let pcol = &mut self.p[col..col + m];
            pcol.copy_from_slice(wcol);
            linalg::solve_lower_transpose(&self.la, ld, m, pcol);
            linalg::solve_lower_transpose(&self.l, ld, m, pcol);
            for v in pcol.iter_mut() {
                *v /= sg;
            }
            // B = L^{-T} V in place.
            linalg::solve_lower_transpose(&self.l, ld, m, &mut self.v[col..col + m]);
        }
        // B beta.
        self.b_beta[..m].fill(0.0);
        for t in 0..n {
            let col = t * ld;
            let bn = self.beta_n[t];
            for i in 0..m {
                self.b_beta[i] += self.v[col + i] * bn;
            }
        }
        // P = B Sigma^{-1} - (B beta) beta^T - B diag(c_n).
        for t in 0..n {
            let col = t * ld;
            let cn = s_flag * self.r_nn[t] + v_flag / sn2;
            let bn = self.beta_n[t];
            for i in 0..m {
                self.p[col + i] -= self.b_beta[i] * bn + self.v[col + i] * cn;
            }
        }
        // S = P B^T.
        for j in 0..m {
            self.s[j * ld..j * ld + m].fill(0.0);
        }
        for t in 0..n {
            let col = t * ld;
            for j in 0..m {
                let bj = self.v[col + j];
                for i in 0..m {
                    self.s[i + j * ld] += self.p[col + i] * bj;
                }
            }
        }
        let c_s = 0.5 * trace_r - v_flag * sum_resid / (2.0 * sn2 * sn2);
        let sum_cn: f64 = (0..n).map(|t| s_flag * self.r_nn[t] + v_flag / sn2).sum();
        if let Some(gt) = grad_theta {
            // log sf: dU = 2U, dK_M = 2 K_M, dk_nn = 2 sf^2.
            let mut g_sf = 0.0;
            for t in 0..n {
                let col = t * ld;
                g_sf += 2.0 * linalg::dot(&self.p[col..col + m], &self.u[col..col + m]);
            }
            for j in 0..m {
                g_sf -= linalg::dot(&self.s[j * ld..j * ld + m], &self.km[j * ld..j * ld + m]);
            }
            g_sf += sf2 * sum_cn;
            gt[0] = g_sf;
            // log l_d.
            self.grad_ls.fill(0.0);
            let w = &self.kernel.inv_sq_lengthscales;
            for t in 0..n {
                let col = t * ld;
                let xt = &x[t * d..(t + 1) * d];
                for i in 0..m {
                    let a = self.p[col + i] * self.u[col + i];
                    let zi = &z[i * d..(i + 1) * d];
                    for dd in 0..d {
                        let diff = xt[dd] - zi[dd];
                        self.grad_ls[dd] += a * diff * diff * w[dd];
                    }
                }
            }
            for j in 0..m {
                let zj = &z[j * d..(j + 1) * d];
                for i in j + 1..m {
                    // -1/2 * 2 (pairs i < j counted once for both triangles)
                    let a = self.s[i + j * ld] * self.km[i + j * ld];
                    let zi = &z[i * d..(i + 1) * d];
                    for dd in 0..d {
                        let diff = zi[dd] - zj[dd];
                        self.grad_ls[dd] -= a * diff * diff * w[dd];
                    }
                }
            }
            match hp.kind {
                KernelKind::SeArd => gt[1..=d].copy_from_slice(&self.grad_ls),
                KernelKind::Se => gt[1] = self.grad_ls.iter().sum(),
            }
            gt[hp.n_params() - 1] = c_s * 2.0 * hp.noise_excess();
        }
        if let Some(gz) = grad_z {
            let w = &self.kernel.inv_sq_lengthscales;
            gz[..m * d].fill(0.0);
            for t in 0..n {
                let col = t * ld;
                let xt = &x[t * d..(t + 1) * d];
                for i in 0..m {
                    let a = self.p[col + i] * self.u[col + i];
                    let zi = &z[i * d..(i + 1) * d];
                    for dd in 0..d {
                        gz[i * d + dd] += a * (xt[dd] - zi[dd]) * w[dd];
                    }
                }
            }
            for j in 0..m {
                let zj = &z[j * d..(j + 1) * d];
                for i in 0..m {
                    if i == j {
                        continue;
                    }
                    let a = self.s[i + j * ld] * self.km[i + j * ld];
                    let zi = &z[i * d..(i + 1) * d];
                    for dd in 0..d {
                        gz[i * d + dd] -= a * (zj[dd] - zi[dd]) * w[dd];
                    }
                }
            }
        }
        Ok(value)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::evidence::EvidenceWorkspace;

    fn data(n: usize, d: usize, seed: u64) -> Vec<f64> {
        let mut s = seed;
        (0..n * d)
            .map(|_| {
                s = s
                    .wrapping_mul(6364136223846793005)
                    .wrapping_add(1442695040888963407);
                (s >> 11) as f64 / (1u64 << 53) as f64 * 4.0 - 2.0
            })
            .collect()
    }

    fn check(objective: SparseObjective, kind: KernelKind) {
        let (n, m, d) = (30, 6, 2);
        let x = data(n, d, 1);
        let y: Vec<f64> = (0..n)
            .map(|i| (x[2 * i]).sin() + 0.3 * x[2 * i + 1])
            .collect();
        let z = data(m, d, 7);
        let ls: &[f64] = if kind == KernelKind::Se {
            &[0.9]
        } else {
            &[0.9, 1.4]
        };
        let hp = Hyperparameters::new(kind, d, ls, 1.3, 0.08, 0.01).unwrap();
        let mut ws = SparseWorkspace::new(n, m, d);
        let np = hp.n_params();
        let mut gt = vec![0.0; np];
        let mut gz = vec![0.0; m * d];
        let f0 = ws
            .nlml(
                objective,
                &hp,
                &z,
                m,
                &x,
                &y,
                n,
                1e-6,
                Some(&mut gt),
                Some(&mut gz),
            )
            .unwrap();
        let f_only = ws
            .nlml(objective, &hp, &z, m, &x, &y, n, 1e-6, None, None)
            .unwrap();
        assert_eq!(f0, f_only);
        let mut p = vec![0.0; np];
        hp.to_params(&mut p);
        let h = 1e-5;
        for j in 0..np {
            let mut hp2 = hp.clone();
            let mut q = p.clone();
            q[j] += h;
            hp2.set_params(&q);
            let fp = ws
                .nlml(objective, &hp2, &z, m, &x, &y, n, 1e-6, None, None)
                .unwrap();
            q[j] -= 2.0 * h;
            hp2.set_params(&q);
            let fm = ws
                .nlml(objective, &hp2, &z, m, &x, &y, n, 1e-6, None, None)
                .unwrap();
            let fd = (fp - fm) / (2.0 * h);
            assert!(
                (fd - gt[j]).abs() < 1e-5 * (1.0 + fd.abs()),
                "{objective:?} theta {j}: {} vs {fd}",
                gt[j]
            );
        }
        for j in 0..m * d {
            let mut z2 = z.clone();
            z2[j] += h;
            let fp = ws
                .nlml(objective, &hp, &z2, m, &x, &y, n, 1e-6, None, None)
                .unwrap();
            z2[j] -= 2.0 * h;
            let fm = ws
                .nlml(objective, &hp, &z2, m, &x, &y, n, 1e-6, None, None)
                .unwrap();
            let fd = (fp - fm) / (2.0 * h);
            assert!(
                (fd - gz[j]).abs() < 1e-5 * (1.0 + fd.abs()),
                "{objective:?} z {j}: {} vs {fd}",
                gz[j]
            );
        }
    }

    #[test]
    fn gradients_match_finite_differences() {
        for obj in [
            SparseObjective::Fitc,
            SparseObjective::Vfe,
            SparseObjective::Dtc,
        ] {
            check(obj, KernelKind::SeArd);
        }
        check(SparseObjective::Fitc, KernelKind::Se);
    }

    #[test]
    fn inducing_inputs_at_the_data_give_the_exact_evidence() {
        let (n, d) = (15, 2);
        let x = data(n, d, 3);
        let y: Vec<f64> = (0..n).map(|i| x[2 * i].cos()).collect();
        let hp = Hyperparameters::new(KernelKind::SeArd, d, &[1.0, 0.8], 1.0, 0.1, 0.0).unwrap();
        let exact = EvidenceWorkspace::new(n, d)
            .nlml(&hp, &x, &y, n, None)
            .unwrap();
        let mut ws = SparseWorkspace::new(n, n, d);
        for obj in [
            SparseObjective::Fitc,
            SparseObjective::Vfe,
            SparseObjective::Dtc,
        ] {
            let v = ws
                .nlml(obj, &hp, &x, n, &x, &y, n, 1e-12, None, None)
                .unwrap();
            assert!((v - exact).abs() < 1e-6, "{obj:?}: {v} vs {exact}");
        }
    }
}
