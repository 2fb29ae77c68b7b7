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

use crate::cholesky;
use crate::error::{GpError, Result, all_finite, at_most, invalid_model, max_abs};
use crate::evidence::EvidenceWorkspace;
use crate::kernel::{Hyperparameters, SeKernel};
use crate::limits::{
    MAX_CAPACITY, MAX_INPUTS, MAX_MAGNITUDE, MAX_MODEL_BYTES, MAX_STATE, gpr_bytes,
};
use crate::linalg;
use crate::ncg::{Ncg, NcgOptions};
use crate::online::{check_bounded, check_hyperparameters, hyperparameters_ok};
use crate::rng::SplitMix64;
use crate::scratch::Scratch;
use crate::stats::{OptimiseReport, finite_or_max};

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
pub struct ExactGpState {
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
        cholesky::inverse(&self.l, self.capacity, n, &mut out, n);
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

    /// Whether `alpha` and `L^{-1} y` are finite and at most [`MAX_STATE`].
    fn is_sane(&self) -> bool {
        let n = self.n;
        max_abs(&self.alpha[..n]) <= MAX_STATE && max_abs(&self.z[..n]) <= MAX_STATE
    }

    /// Replaces the hyperparameters and refactorises; on failure the old ones stay.
    /// Hyperparameters of another shape or with a non-finite or non-positive kernel or
    /// noise are refused.
    pub fn set_hyperparameters(&mut self, hp: Hyperparameters) -> Result<()> {
        if !(hp.kind == self.hp.kind && hyperparameters_ok(&hp, self.hp.n_in)) {
            return Err(GpError::InvalidConfig {
                field: "hyperparameters",
                reason: "must have the model's shape and a finite positive kernel and noise".into(),
            });
        }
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
        if !cholesky::factor(&mut self.l, ld, n) {
            return Err(GpError::NotPositiveDefinite("K + sn^2 I"));
        }
        self.z[..n].copy_from_slice(&self.y[..n]);
        cholesky::solve_lower(&self.l, ld, n, &mut self.z[..n]);
        self.alpha[..n].copy_from_slice(&self.z[..n]);
        cholesky::solve_lower_transpose(&self.l, ld, n, &mut self.alpha[..n]);
        if !self.is_sane() {
            return Err(GpError::NonFiniteUpdate {
                output: 0,
                field: "alpha",
            });
        }
        Ok(())
    }

    /// Appends one point (normalised input `x`, target minus prior `y`) by extending the
    /// Cholesky factor, `O(N^2)`, allocation-free. Fails, leaving the model unchanged,
    /// when the capacity is exhausted, the new pivot is not positive, or `L^{-1} y` or
    /// `alpha` would be non-finite or larger than [`MAX_STATE`].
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
        let pivot = cholesky::border(
            &self.l,
            ld,
            n,
            k,
            self.kernel.diag() + self.hp.noise_variance(),
        );
        if !(pivot > 0.0 && pivot.is_finite()) {
            return Err(GpError::NotPositiveDefinite("K + sn^2 I (new point)"));
        }
        let dn = pivot.sqrt();
        let zn = (y - linalg::dot(&k[..n], &self.z[..n])) / dn;
        if !at_most(zn.abs(), MAX_STATE) {
            return Err(GpError::NonFiniteUpdate {
                output: 0,
                field: "z",
            });
        }
        // Everything below writes only beyond the first `n` points until `n` grows.
        cholesky::append(&mut self.l, ld, n, k, pivot);
        self.z[n] = zn;
        let m = n + 1;
        // The new alpha, in scratch first: committed only if it is finite.
        k[..m].copy_from_slice(&self.z[..m]);
        cholesky::solve_lower_transpose(&self.l, ld, m, &mut k[..m]);
        if !at_most(max_abs(&k[..m]), MAX_STATE) {
            return Err(GpError::NonFiniteUpdate {
                output: 0,
                field: "alpha",
            });
        }
        self.alpha[..m].copy_from_slice(&k[..m]);
        self.x[n * d..(n + 1) * d].copy_from_slice(x);
        self.y[n] = y;
        self.n = m;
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
        cholesky::solve_lower_transpose(&self.l, self.capacity, m, &mut self.alpha[..m]);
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
            cholesky::solve_lower(&self.l, self.capacity, n, &mut k[..n]);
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
    if !ncg.best_value().is_finite() || !all_finite(ncg.best()) {
        return Err(GpError::NotPositiveDefinite(
            "K + sn^2 I at the initial hyperparameters",
        ));
    }
    let mut best = hp0.clone();
    best.set_params(ncg.best());
    Ok((
        best,
        OptimiseReport {
            initial_nlml: finite_or_max(ncg.initial_value()),
            final_nlml: finite_or_max(ncg.best_value()),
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

impl ExactGpState {
    /// The capacity (points) this state asks for.
    pub(crate) fn capacity(&self) -> usize {
        self.capacity
    }

    /// Builds the GP, checking the sizes (against [`MAX_CAPACITY`], [`MAX_INPUTS`] and
    /// the memory budget for one output) before allocating; then validates it
    /// ([`ExactGp::validate`]). `path` names it in errors.
    pub(crate) fn into_gp(self, path: &str) -> Result<ExactGp> {
        let f = |field: &str| format!("{path}.{field}");
        let d = self.hyperparameters.n_in;
        if d == 0 || d > MAX_INPUTS {
            return Err(invalid_model(
                f("hyperparameters.n_in"),
                format!("{d} is not in 1..=MAX_INPUTS"),
            ));
        }
        let cap = self.capacity;
        if cap > MAX_CAPACITY || gpr_bytes(cap, d, 1, 0).is_none_or(|b| b > MAX_MODEL_BYTES) {
            return Err(invalid_model(
                f("capacity"),
                format!("{cap} is above MAX_CAPACITY or needs more than MAX_MODEL_BYTES"),
            ));
        }
        let n = self.y.len();
        if n > cap {
            return Err(invalid_model(
                f("y"),
                format!("{n} points exceed the capacity {cap}"),
            ));
        }
        for (field, got, expected) in [
            ("x", self.x.len(), n * d),
            ("l_packed", self.l_packed.len(), n * (n + 1) / 2),
            ("z", self.z.len(), n),
            ("alpha", self.alpha.len(), n),
        ] {
            if got != expected {
                return Err(invalid_model(
                    f(field),
                    format!("has {got} values, expected {expected} ({n} points)"),
                ));
            }
        }
        check_hyperparameters(&f("hyperparameters"), &self.hyperparameters, d)?;
        let mut gp = ExactGp::new(self.hyperparameters, cap);
        let ld = gp.capacity;
        let mut off = 0;
        for j in 0..n {
            gp.l[j + j * ld..n + j * ld].copy_from_slice(&self.l_packed[off..off + n - j]);
            off += n - j;
        }
        gp.x[..self.x.len()].copy_from_slice(&self.x);
        gp.y[..n].copy_from_slice(&self.y);
        gp.z[..n].copy_from_slice(&self.z);
        gp.alpha[..n].copy_from_slice(&self.alpha);
        gp.n = n;
        gp.validate(path)?;
        Ok(gp)
    }
}

impl ExactGp {
    /// Checks a loaded exact GP: every number finite and within its bound, `L` the
    /// Cholesky factor of `K + sn^2 I` of the held points (to round-off, `O(N^3)`),
    /// `L^{-1} y` and `alpha` consistent with it. `path` names it in errors.
    pub(crate) fn validate(&self, path: &str) -> Result<()> {
        let f = |field: &str| format!("{path}.{field}");
        let (n, ld, d) = (self.n, self.capacity, self.hp.n_in);
        check_bounded(&f("x"), &self.x[..n * d], MAX_MAGNITUDE)?;
        check_bounded(&f("y"), &self.y[..n], MAX_MAGNITUDE)?;
        check_bounded(&f("z"), &self.z[..n], MAX_STATE)?;
        check_bounded(&f("alpha"), &self.alpha[..n], MAX_STATE)?;
        let sn2 = self.hp.noise_variance();
        let scale = self.kernel.diag() + sn2;
        for j in 0..n {
            let col = &self.l[j * ld..j * ld + n];
            if !(col[j] > 0.0 && col[j].is_finite()) {
                return Err(invalid_model(
                    f("l_packed"),
                    format!("diagonal {j} of the Cholesky factor is {}", col[j]),
                ));
            }
            if let Some(i) = (j..n).find(|&i| !at_most(col[i].abs(), MAX_STATE)) {
                return Err(invalid_model(
                    f("l_packed"),
                    format!("entry ({i}, {j}) of the Cholesky factor is {}", col[i]),
                ));
            }
        }
        // L L^T = K + sn^2 I to round-off (a backward-stable factorisation, batch or
        // incremental, is within a few n eps of it).
        let tol = 1e-8 * scale;
        for j in 0..n {
            let xj = &self.x[j * d..(j + 1) * d];
            for i in j..n {
                let mut s = 0.0;
                for k in 0..=j {
                    s += self.l[i + k * ld] * self.l[j + k * ld];
                }
                let kij = if i == j {
                    self.kernel.diag() + sn2
                } else {
                    self.kernel.eval(&self.x[i * d..(i + 1) * d], xj)
                };
                if !at_most((s - kij).abs(), tol) {
                    return Err(invalid_model(
                        f("l_packed"),
                        format!(
                            "is not the Cholesky factor of K + sn^2 I of the points: \
                             (L L^T)({i}, {j}) = {s}, K + sn^2 I = {kij}"
                        ),
                    ));
                }
            }
        }
        // L z = y and L^T alpha = z, to round-off.
        for i in 0..n {
            let (mut s, mut a) = (0.0, 0.0);
            for k in 0..=i {
                let t = self.l[i + k * ld] * self.z[k];
                s += t;
                a += t.abs();
            }
            if !at_most(
                (s - self.y[i]).abs(),
                1e-8 * (a + self.y[i].abs()) + f64::MIN_POSITIVE,
            ) {
                return Err(invalid_model(
                    format!("{path}.z[{i}]"),
                    "does not solve L z = y",
                ));
            }
            let (mut s, mut a) = (0.0, 0.0);
            for k in i..n {
                let t = self.l[k + i * ld] * self.alpha[k];
                s += t;
                a += t.abs();
            }
            if !at_most(
                (s - self.z[i]).abs(),
                1e-8 * (a + self.z[i].abs()) + f64::MIN_POSITIVE,
            ) {
                return Err(invalid_model(
                    format!("{path}.alpha[{i}]"),
                    "does not solve L^T alpha = z",
                ));
            }
        }
        Ok(())
    }
}

impl<'de> Deserialize<'de> for ExactGp {
    fn deserialize<D: Deserializer<'de>>(d: D) -> std::result::Result<Self, D::Error> {
        ExactGpState::deserialize(d)?
            .into_gp("exact GP")
            .map_err(serde::de::Error::custom)
    }
}
