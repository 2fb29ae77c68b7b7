//! Exact Gaussian-process regression for one output (thesis 3.2.3), the reference for
//! the sparse models.
//!
//! `K_y = K(X, X) + sn^2 I = L L^T` (Cholesky), `alpha = K_y^{-1} y` with `y` the targets
//! minus the prior mean; prediction (3.13) with the prior mean of thesis 5.3:
//! `mu(x*) = m(x*) + k*^T alpha` in `O(N D)` and `V(x*) = k(x*, x*) - ||L^{-1} k*||^2`
//! (clamped at zero) in `O(N^2)`. Points can be appended one at a time up to the
//! capacity fixed at construction by extending the Cholesky factor in `O(N^2)`, without
//! allocating.
//!
//! This is a building block: it takes normalised inputs of length `D` with finite values
//! and targets minus the prior mean, unchecked. The multi-output models ([`crate::Sogp`],
//! [`crate::Spgp`], [`crate::Gpr`]) validate, normalise and apply the prior.

use serde::{Deserialize, Deserializer, Serialize, Serializer};

use crate::error::{GpError, Result};
use crate::evidence::EvidenceWorkspace;
use crate::kernel::{Hyperparameters, SeKernel};
use crate::linalg;
use crate::ncg::{Ncg, NcgOptions};
use crate::rng::SplitMix64;
use crate::scratch::Scratch;
use crate::stats::OptimiseReport;

/// An exact GP for one output on normalised inputs.
#[derive(Debug, Clone)]
pub struct ExactGp {
    hp: Hyperparameters,
    kernel: SeKernel,
    capacity: usize,
    n: usize,
    /// Row-major inputs, `capacity x D`.
    x: Vec<f64>,
    /// Targets minus the prior mean.
    y: Vec<f64>,
    /// Lower Cholesky factor of `K_y`, column-major with leading dimension `capacity`.
    l: Vec<f64>,
    /// `L^{-1} y`.
    z: Vec<f64>,
    /// `K_y^{-1} y`.
    alpha: Vec<f64>,
    scratch: Scratch,
}

/// What is saved of an [`ExactGp`]: data, hyperparameters and the factorisation (the
/// lower triangle of `L` packed by columns), so that a loaded model predicts exactly as
/// the saved one however it was built (batch or incrementally).
#[derive(Serialize, Deserialize)]
struct ExactGpState {
    hyperparameters: Hyperparameters,
    capacity: usize,
    x: Vec<f64>,
    y: Vec<f64>,
    l_packed: Vec<f64>,
    z: Vec<f64>,
    alpha: Vec<f64>,
}

impl ExactGp {
    /// An empty GP holding at most `capacity` points.
    pub fn new(hp: Hyperparameters, capacity: usize) -> Self {
        let d = hp.n_in;
        Self {
            kernel: hp.kernel(),
            hp,
            capacity,
            n: 0,
            x: vec![0.0; capacity * d],
            y: vec![0.0; capacity],
            l: vec![0.0; capacity * capacity],
            z: vec![0.0; capacity],
            alpha: vec![0.0; capacity],
            scratch: Scratch::new(capacity),
        }
    }

    /// The hyperparameters in use.
    pub fn hyperparameters(&self) -> &Hyperparameters {
        &self.hp
    }

    /// Training points held.
    pub fn len(&self) -> usize {
        self.n
    }

    /// Whether no point is held.
    pub fn is_empty(&self) -> bool {
        self.n == 0
    }

    /// Maximum number of points.
    pub fn capacity(&self) -> usize {
        self.capacity
    }

    /// The training inputs (row-major, normalised).
    pub fn inputs(&self) -> &[f64] {
        &self.x[..self.n * self.hp.n_in]
    }

    /// The training targets minus the prior mean.
    pub fn targets(&self) -> &[f64] {
        &self.y[..self.n]
    }

    /// `alpha = K_y^{-1} y`.
    pub fn alpha(&self) -> &[f64] {
        &self.alpha[..self.n]
    }

    /// `K_y^{-1}` as a dense column-major `N x N` matrix (for tests and diagnostics).
    pub fn precision(&self) -> Vec<f64> {
        let n = self.n;
        let mut out = vec![0.0; n * n];
        linalg::inverse_from_cholesky(&self.l, self.capacity, n, &mut out, n);
        out
    }

    /// Replaces the training set (growing the capacity if needed) and factorises.
    pub fn set_data(&mut self, x: &[f64], y: &[f64]) -> Result<()> {
        let d = self.hp.n_in;
        let n = y.len();
        if x.len() != n * d {
            return Err(GpError::InvalidData(format!(
                "{} input values for {n} targets of dimension {d}",
                x.len()
            )));
        }
        if n > self.capacity {
            *self = Self::new(self.hp.clone(), n);
        }
        self.x[..n * d].copy_from_slice(x);
        self.y[..n].copy_from_slice(y);
        self.n = n;
        let r = self.factorise();
        if r.is_err() {
            self.n = 0;
        }
        r
    }

    /// Replaces the hyperparameters and refactorises; on failure the old ones stay.
    pub fn set_hyperparameters(&mut self, hp: Hyperparameters) -> Result<()> {
        let old = std::mem::replace(&mut self.hp, hp);
        self.kernel.set_from(&self.hp);
        if let Err(e) = self.factorise() {
            self.hp = old;
            self.kernel.set_from(&self.hp);
            self.factorise()?;
            return Err(e);
        }
        Ok(())
    }

    /// Cholesky of `K_y` and `alpha` from the held data.
    fn factorise(&mut self) -> Result<()> {
        let (n, ld, d) = (self.n, self.capacity, self.hp.n_in);
        let sn2 = self.hp.noise_variance();
        for j in 0..n {
            let xj = &self.x[j * d..(j + 1) * d];
            self.l[j + j * ld] = self.kernel.diag() + sn2;
            for i in j + 1..n {
                self.l[i + j * ld] = self.kernel.eval(&self.x[i * d..(i + 1) * d], xj);
            }
        }
        if !linalg::cholesky(&mut self.l, ld, n) {
            return Err(GpError::NotPositiveDefinite("K + sn^2 I"));
        }
        self.z[..n].copy_from_slice(&self.y[..n]);
        linalg::solve_lower(&self.l, ld, n, &mut self.z[..n]);
        self.alpha[..n].copy_from_slice(&self.z[..n]);
        linalg::solve_lower_transpose(&self.l, ld, n, &mut self.alpha[..n]);
        Ok(())
    }

    /// Appends one point (normalised input `x`, target minus prior `y`) by extending the
    /// Cholesky factor, `O(N^2)`, allocation-free. Fails, leaving the model unchanged,
    /// when the capacity is exhausted or the new pivot is not positive.
    pub fn add(&mut self, x: &[f64], y: f64) -> Result<()> {
        let (n, ld, d) = (self.n, self.capacity, self.hp.n_in);
        if n == self.capacity {
            return Err(GpError::CapacityExhausted {
                what: "training points",
                capacity: self.capacity,
            });
        }
        let k = self.scratch.get_mut(self.capacity);
        self.kernel.cross(&self.x, n, x, k);
        // l = L^{-1} k: the new row of L.
        linalg::solve_lower(&self.l, ld, n, &mut k[..n]);
        let pivot = self.kernel.diag() + self.hp.noise_variance() - linalg::dot(&k[..n], &k[..n]);
        if !(pivot > 0.0 && pivot.is_finite()) {
            return Err(GpError::NotPositiveDefinite("K + sn^2 I (new point)"));
        }
        let dn = pivot.sqrt();
        for j in 0..n {
            self.l[n + j * ld] = k[j];
        }
        self.l[n + n * ld] = dn;
        self.z[n] = (y - linalg::dot(&k[..n], &self.z[..n])) / dn;
        self.x[n * d..(n + 1) * d].copy_from_slice(x);
        self.y[n] = y;
        self.n = n + 1;
        let m = self.n;
        self.alpha[..m].copy_from_slice(&self.z[..m]);
        linalg::solve_lower_transpose(&self.l, ld, m, &mut self.alpha[..m]);
        Ok(())
    }

    /// Removes the most recently added point (undoes [`ExactGp::add`]), `O(N^2)`.
    pub fn remove_last(&mut self) {
        if self.n == 0 {
            return;
        }
        self.n -= 1;
        let m = self.n;
        self.alpha[..m].copy_from_slice(&self.z[..m]);
        linalg::solve_lower_transpose(&self.l, self.capacity, m, &mut self.alpha[..m]);
    }

    /// Posterior mean of the residual at the normalised input `x`: `k*^T alpha`, `O(N D)`.
    pub fn predict_mean(&self, x: &[f64]) -> f64 {
        let d = self.hp.n_in;
        let mut mu = 0.0;
        for i in 0..self.n {
            mu += self.alpha[i] * self.kernel.eval(&self.x[i * d..(i + 1) * d], x);
        }
        mu
    }

    /// Posterior mean of the residual and variance of the latent function (3.13).
    pub fn predict(&self, x: &[f64]) -> (f64, f64) {
        let n = self.n;
        self.scratch.with(self.capacity, |k| {
            self.kernel.cross(&self.x, n, x, k);
            let mu = linalg::dot(&k[..n], &self.alpha[..n]);
            linalg::solve_lower(&self.l, self.capacity, n, &mut k[..n]);
            let var = self.kernel.diag() - linalg::dot(&k[..n], &k[..n]);
            (mu, var.max(0.0))
        })
    }

    /// Negative log marginal likelihood of the held data under the current
    /// hyperparameters.
    pub fn nlml(&self) -> f64 {
        let n = self.n;
        let mut log_det_half = 0.0;
        for i in 0..n {
            log_det_half += self.l[i + i * self.capacity].ln();
        }
        0.5 * linalg::dot(&self.z[..n], &self.z[..n])
            + log_det_half
            + 0.5 * n as f64 * crate::evidence::LN_2PI
    }

    /// Learns the hyperparameters by NCG on the evidence of (a seeded random subset of at
    /// most `max_points` of) the held data, then refactorises with the best ones found.
    pub fn optimise(
        &mut self,
        options: &NcgOptions,
        max_points: usize,
        seed: u64,
    ) -> Result<OptimiseReport> {
        let d = self.hp.n_in;
        let (xs, ys) = if self.n > max_points {
            let idx = SplitMix64::new(seed).subset(self.n, max_points);
            let mut xs = Vec::with_capacity(max_points * d);
            let mut ys = Vec::with_capacity(max_points);
            for &i in &idx {
                xs.extend_from_slice(&self.x[i * d..(i + 1) * d]);
                ys.push(self.y[i]);
            }
            (xs, ys)
        } else {
            (self.inputs().to_vec(), self.targets().to_vec())
        };
        let m = ys.len();
        let (best, report) = optimise_evidence(&self.hp, &xs, &ys, m, options)?;
        self.set_hyperparameters(best)?;
        Ok(report)
    }
}

/// Minimises the exact negative log marginal likelihood of `n` points from `hp0`;
/// returns the best hyperparameters found and a report.
pub(crate) fn optimise_evidence(
    hp0: &Hyperparameters,
    x: &[f64],
    y: &[f64],
    n: usize,
    options: &NcgOptions,
) -> Result<(Hyperparameters, OptimiseReport)> {
    let mut ws = EvidenceWorkspace::new(n, hp0.n_in);
    let mut hp = hp0.clone();
    let mut p0 = vec![0.0; hp.n_params()];
    hp0.to_params(&mut p0);
    let mut ncg = Ncg::new(&p0, options.clone());
    let mut objective = |p: &[f64], g: &mut [f64]| {
        hp.set_params(p);
        ws.nlml(&hp, x, y, n, Some(g)).unwrap_or(f64::NAN)
    };
    let status = ncg.minimise(&mut objective);
    if !ncg.best_value().is_finite() {
        return Err(GpError::NotPositiveDefinite(
            "K + sn^2 I at the initial hyperparameters",
        ));
    }
    let mut best = hp0.clone();
    best.set_params(ncg.best());
    Ok((
        best,
        OptimiseReport {
            initial_nlml: ncg.initial_value(),
            final_nlml: ncg.best_value(),
            iterations: ncg.iterations(),
            evaluations: ncg.evaluations(),
            status,
            points: n,
        },
    ))
}

impl Serialize for ExactGp {
    fn serialize<S: Serializer>(&self, s: S) -> std::result::Result<S::Ok, S::Error> {
        let (n, ld) = (self.n, self.capacity);
        let mut l_packed = Vec::with_capacity(n * (n + 1) / 2);
        for j in 0..n {
            l_packed.extend_from_slice(&self.l[j + j * ld..n + j * ld]);
        }
        ExactGpState {
            hyperparameters: self.hp.clone(),
            capacity: self.capacity,
            x: self.inputs().to_vec(),
            y: self.targets().to_vec(),
            l_packed,
            z: self.z[..n].to_vec(),
            alpha: self.alpha[..n].to_vec(),
        }
        .serialize(s)
    }
}

impl<'de> Deserialize<'de> for ExactGp {
    fn deserialize<D: Deserializer<'de>>(d: D) -> std::result::Result<Self, D::Error> {
        let st = ExactGpState::deserialize(d)?;
        let n = st.y.len();
        if st.x.len() != n * st.hyperparameters.n_in
            || n > st.capacity
            || st.l_packed.len() != n * (n + 1) / 2
            || st.z.len() != n
            || st.alpha.len() != n
            || !st.hyperparameters.is_finite()
        {
            return Err(serde::de::Error::custom("inconsistent exact GP state"));
        }
        let mut gp = ExactGp::new(st.hyperparameters, st.capacity);
        let ld = gp.capacity;
        let mut off = 0;
        for j in 0..n {
            gp.l[j + j * ld..n + j * ld].copy_from_slice(&st.l_packed[off..off + n - j]);
            off += n - j;
        }
        gp.x[..st.x.len()].copy_from_slice(&st.x);
        gp.y[..n].copy_from_slice(&st.y);
        gp.z[..n].copy_from_slice(&st.z);
        gp.alpha[..n].copy_from_slice(&st.alpha);
        gp.n = n;
        Ok(gp)
    }
}
