//! SPGP / FITC for one output (Snelson and Ghahramani 2006; thesis 3.2.4): `M`
//! pseudo-inputs `Z` and the hyperparameters learned jointly by NCG on the FITC
//! likelihood ([`crate::sparse_evidence`]), with an incremental mode.
//!
//! Posterior (3.16), kept in whitened form: with `K_M = L L^T`, `v_n = L^{-1} k_M(x_n)`,
//! `gamma_n = k_nn - ||v_n||^2 + sn^2` (the FITC diagonal (3.14) plus noise),
//! `B_w = I + sum_n v_n v_n^T / gamma_n = L_B L_B^T` and `b_w = sum_n v_n y_n / gamma_n`:
//!
//! - mean `mu(x*) = m(x*) + k*^T w` with `w = L^{-T} B_w^{-1} b_w` (`= A^{-1} K_MN Gamma^{-1} y`),
//!   `O(M D)`;
//! - latent variance `k** - ||L^{-1} k*||^2 + ||L_B^{-1} L^{-1} k*||^2`
//!   (`= k** - k*^T (K_M^{-1} - A^{-1}) k*`), `O(M^2)`, clamped at zero.
//!
//! Because `B_w` and `b_w` are sums over samples, a new sample enters with a rank-one
//! Cholesky update in `O(M^2 + M D)`, allocation-free ([`FitcGp::add`]): the incremental
//! mode of thesis chapter 5. Samples are also kept in a bounded buffer (the `window`);
//! [`FitcGp::learn_step`] re-optimises `Z` and the hyperparameters on it in steps of one
//! likelihood evaluation, and when an optimisation finishes with a better likelihood the
//! new values are swapped in and the posterior is rebuilt from the buffer. Until `M`
//! distinct samples have arrived, each new sample also becomes a pseudo-input.
//!
//! This is a building block: it takes normalised inputs of length `D` with finite values
//! and targets minus the prior mean, unchecked. The multi-output models ([`crate::Sogp`],
//! [`crate::Spgp`], [`crate::Gpr`]) validate, normalise and apply the prior.

use serde::{Deserialize, Serialize};

use crate::hyperlearn::LearnStatus;
use crate::kernel::{Hyperparameters, SeKernel};
use crate::linalg;
use crate::ncg::{Ncg, NcgOptions, NcgStatus};
use crate::rng::SplitMix64;
use crate::scratch::Scratch;
use crate::sparse_evidence::{SparseObjective, SparseWorkspace};
use crate::stats::OptimiseReport;
use crate::window::Window;

/// Largest magnitude of a log-hyperparameter explored.
const MAX_LOG: f64 = 15.0;

/// The FITC posterior in whitened form for up to `ld` pseudo-inputs.
#[derive(Debug, Clone, Serialize, Deserialize)]
struct Posterior {
    ld: usize,
    m: usize,
    /// Cholesky factor of `K_M + jitter sf^2 I`.
    l: Vec<f64>,
    /// Cholesky factor of `B_w`.
    lb: Vec<f64>,
    bw: Vec<f64>,
    w: Vec<f64>,
    samples: u64,
    #[serde(skip)]
    v: Vec<f64>,
}

impl Posterior {
    fn new(ld: usize) -> Self {
        Self {
            ld,
            m: 0,
            l: vec![0.0; ld * ld],
            lb: vec![0.0; ld * ld],
            bw: vec![0.0; ld],
            w: vec![0.0; ld],
            samples: 0,
            v: vec![0.0; ld],
        }
    }

    /// Factorises `K_M` for `m` pseudo-inputs `z` and empties the posterior.
    fn reset(&mut self, kernel: &SeKernel, jitter: f64, z: &[f64], m: usize) -> bool {
        let (ld, d) = (self.ld, kernel.n_in());
        self.v.resize(ld, 0.0);
        self.m = m;
        let sf2 = kernel.diag();
        for j in 0..m {
            let zj = &z[j * d..(j + 1) * d];
            self.l[j + j * ld] = sf2 * (1.0 + jitter);
            for i in j + 1..m {
                self.l[i + j * ld] = kernel.eval(&z[i * d..(i + 1) * d], zj);
            }
        }
        for j in 0..m {
            self.lb[j * ld..j * ld + m].fill(0.0);
            self.lb[j + j * ld] = 1.0;
        }
        self.bw[..m].fill(0.0);
        self.w[..m].fill(0.0);
        self.samples = 0;
        linalg::cholesky(&mut self.l, ld, m)
    }

    /// Adds one sample to `B_w` and `b_w` (rank-one Cholesky update); call
    /// [`Posterior::solve`] afterwards.
    fn absorb(&mut self, kernel: &SeKernel, sn2: f64, z: &[f64], x: &[f64], y: f64) {
        let (m, ld) = (self.m, self.ld);
        let v = &mut self.v[..m];
        kernel.cross(z, m, x, v);
        linalg::solve_lower(&self.l, ld, m, v);
        let qnn = linalg::dot(v, v);
        // (3.14) with k(x_n, x_n): lambda_n = k_nn - q_nn; gamma_n = lambda_n + sn^2.
        let gamma = (kernel.diag() - qnn).max(0.0) + sn2;
        let c = y / gamma;
        for (b, vi) in self.bw[..m].iter_mut().zip(v.iter()) {
            *b += c * vi;
        }
        let s = 1.0 / gamma.sqrt();
        for vi in v.iter_mut() {
            *vi *= s;
        }
        linalg::cholesky_rank1_update(&mut self.lb, ld, m, v);
        self.samples += 1;
    }

    /// `w = L^{-T} L_B^{-T} L_B^{-1} b_w`.
    fn solve(&mut self) {
        let (m, ld) = (self.m, self.ld);
        let w = &mut self.w[..m];
        w.copy_from_slice(&self.bw[..m]);
        linalg::solve_lower(&self.lb, ld, m, w);
        linalg::solve_lower_transpose(&self.lb, ld, m, w);
        linalg::solve_lower_transpose(&self.l, ld, m, w);
    }
}

/// One output of an SPGP on normalised inputs (targets minus the prior mean).
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct FitcGp {
    hp: Hyperparameters,
    kernel: SeKernel,
    /// Capacity `M`.
    capacity: usize,
    jitter: f64,
    /// Pseudo-inputs, row-major `M x D` (the first `post.m` in use).
    z: Vec<f64>,
    post: Posterior,
    data: Window,
    // Learning state.
    ncg: Ncg,
    running: bool,
    params: Vec<f64>,
    trial_hp: Hyperparameters,
    snap_x: Vec<f64>,
    snap_y: Vec<f64>,
    n_snap: usize,
    runs: u64,
    swaps: u64,
    last: Option<OptimiseReport>,
    #[serde(skip)]
    sparse: Option<SparseWorkspace>,
    #[serde(skip)]
    scratch: Scratch,
}

impl FitcGp {
    /// An SPGP with capacity `M` pseudo-inputs, a buffer of `window` samples, jitter
    /// `jitter sf^2` on `K_M`, and NCG `options` for learning. It has no pseudo-input
    /// yet: the first `M` distinct samples become pseudo-inputs (or call
    /// [`FitcGp::set_pseudo_inputs`]).
    pub fn new(
        hp: Hyperparameters,
        capacity: usize,
        window: usize,
        jitter: f64,
        options: NcgOptions,
    ) -> Self {
        let d = hp.n_in;
        let np = hp.n_params() + capacity * d;
        Self {
            kernel: hp.kernel(),
            trial_hp: hp.clone(),
            hp,
            capacity,
            jitter,
            z: vec![0.0; capacity * d],
            post: Posterior::new(capacity),
            data: Window::new(window, d),
            ncg: Ncg::new(&vec![0.0; np], options),
            running: false,
            params: vec![0.0; np],
            snap_x: vec![0.0; window * d],
            snap_y: vec![0.0; window],
            n_snap: 0,
            runs: 0,
            swaps: 0,
            last: None,
            sparse: Some(SparseWorkspace::new(window, capacity, d)),
            scratch: Scratch::new(capacity),
        }
    }

    /// Sizes the buffers that are not serialised (after deserialisation).
    pub(crate) fn restore(&mut self) {
        self.post.v.resize(self.capacity, 0.0);
        self.scratch.ensure(self.capacity);
        if self.sparse.is_none() {
            self.sparse = Some(SparseWorkspace::new(
                self.data.capacity(),
                self.capacity,
                self.hp.n_in,
            ));
        }
    }

    /// The hyperparameters in use.
    pub fn hyperparameters(&self) -> &Hyperparameters {
        &self.hp
    }

    /// Pseudo-inputs in use, row-major `m x D`.
    pub fn pseudo_inputs(&self) -> &[f64] {
        &self.z[..self.post.m * self.hp.n_in]
    }

    /// Capacity `M`.
    pub fn capacity(&self) -> usize {
        self.capacity
    }

    /// Samples in the posterior (since the last rebuild).
    pub fn samples(&self) -> u64 {
        self.post.samples
    }

    /// The buffer of recent samples.
    pub fn data(&self) -> &Window {
        &self.data
    }

    /// Completed optimisations and how many of them were swapped in.
    pub fn learning_runs(&self) -> (u64, u64) {
        (self.runs, self.swaps)
    }

    /// Whether an optimisation is in progress.
    pub fn is_learning(&self) -> bool {
        self.running
    }

    /// The report of the last completed optimisation.
    pub fn last_report(&self) -> Option<&OptimiseReport> {
        self.last.as_ref()
    }

    /// Rebuilds the posterior from the buffered samples, `O(W M^2)`.
    fn rebuild_from_buffer(&mut self) -> bool {
        if !self
            .post
            .reset(&self.kernel, self.jitter, &self.z, self.post.m)
        {
            return false;
        }
        let sn2 = self.hp.noise_variance();
        for t in 0..self.data.len() {
            let (x, y, _) = self.data.get(t);
            self.post.absorb(&self.kernel, sn2, &self.z, x, y);
        }
        self.post.solve();
        true
    }

    /// Replaces the pseudo-inputs (`m <= M` row-major rows) and rebuilds the posterior
    /// from the buffer. Returns `false` (pseudo-inputs unchanged) if `K_M` is singular,
    /// `m > M`, `z` is too short or not finite.
    pub fn set_pseudo_inputs(&mut self, z: &[f64], m: usize) -> bool {
        let d = self.hp.n_in;
        if m > self.capacity || z.len() < m * d || z[..m * d].iter().any(|v| !v.is_finite()) {
            return false;
        }
        let old_m = self.post.m;
        let old = self.z.clone();
        self.z[..m * d].copy_from_slice(&z[..m * d]);
        self.post.m = m;
        if self.rebuild_from_buffer() {
            return true;
        }
        self.z = old;
        self.post.m = old_m;
        self.rebuild_from_buffer();
        false
    }

    /// Chooses `min(M, n)` pseudo-inputs as a seeded random subset of the `n` row-major
    /// points `x` (Snelson's initialisation).
    pub fn init_pseudo_inputs(&mut self, x: &[f64], n: usize, seed: u64) -> bool {
        let d = self.hp.n_in;
        let idx = SplitMix64::new(seed).subset(n, self.capacity);
        let mut z = vec![0.0; idx.len() * d];
        for (j, &i) in idx.iter().enumerate() {
            z[j * d..(j + 1) * d].copy_from_slice(&x[i * d..(i + 1) * d]);
        }
        self.set_pseudo_inputs(&z, idx.len())
    }

    /// Incremental update with one sample (normalised input, target minus prior):
    /// `O(M^2 + M D)`, allocation-free. The sample is also buffered for learning; while
    /// fewer than `M` pseudo-inputs exist, a novel sample becomes one (and the posterior
    /// is rebuilt from the buffer).
    pub fn add(&mut self, x: &[f64], y: f64) {
        self.data.push(x, y, self.post.samples + 1);
        let m = self.post.m;
        if m < self.capacity && self.is_novel(x) {
            let d = self.hp.n_in;
            self.z[m * d..(m + 1) * d].copy_from_slice(x);
            self.post.m = m + 1;
            if !self.rebuild_from_buffer() {
                self.post.m = m;
                self.rebuild_from_buffer();
            }
            return;
        }
        if m == 0 {
            return;
        }
        self.post
            .absorb(&self.kernel, self.hp.noise_variance(), &self.z, x, y);
        self.post.solve();
    }

    /// Whether `x` is far enough from the pseudo-inputs to become one.
    fn is_novel(&mut self, x: &[f64]) -> bool {
        let (m, ld) = (self.post.m, self.capacity);
        let v = &mut self.post.v[..m];
        self.kernel.cross(&self.z, m, x, v);
        linalg::solve_lower(&self.post.l, ld, m, v);
        let gamma = self.kernel.diag() * (1.0 + self.jitter) - linalg::dot(v, v);
        gamma > 1e-4 * self.kernel.diag()
    }

    /// Replaces the posterior by the one of `n` row-major samples (normalised inputs,
    /// targets minus prior), `O(N M^2)`; the last `window` of them fill the buffer.
    pub fn fit_posterior(&mut self, x: &[f64], y: &[f64], n: usize) -> bool {
        let d = self.hp.n_in;
        if !self
            .post
            .reset(&self.kernel, self.jitter, &self.z, self.post.m)
        {
            return false;
        }
        self.data.clear();
        let sn2 = self.hp.noise_variance();
        for t in 0..n {
            let xt = &x[t * d..(t + 1) * d];
            self.post.absorb(&self.kernel, sn2, &self.z, xt, y[t]);
            self.data.push(xt, y[t], t as u64 + 1);
        }
        self.post.solve();
        true
    }

    /// Posterior mean of the residual at `x`: `k*^T w`, `O(M D)`, no scratch.
    pub fn predict_mean(&self, x: &[f64]) -> f64 {
        let d = self.hp.n_in;
        let mut mu = 0.0;
        for i in 0..self.post.m {
            mu += self.post.w[i] * self.kernel.eval(&self.z[i * d..(i + 1) * d], x);
        }
        mu
    }

    /// Posterior mean of the residual and latent variance at `x` (3.16), `O(M^2 + M D)`,
    /// allocation-free.
    pub fn predict(&self, x: &[f64]) -> (f64, f64) {
        let (m, ld) = (self.post.m, self.capacity);
        self.scratch.with(self.capacity, |k| {
            let k = &mut k[..m];
            self.kernel.cross(&self.z, m, x, k);
            let mu = linalg::dot(k, &self.post.w[..m]);
            linalg::solve_lower(&self.post.l, ld, m, k);
            let a = linalg::dot(k, k);
            linalg::solve_lower(&self.post.lb, ld, m, k);
            let b = linalg::dot(k, k);
            (mu, (self.kernel.diag() - a + b).max(0.0))
        })
    }

    /// Negative FITC log likelihood of the buffered samples under the current model.
    pub fn buffer_nlml(&mut self) -> Option<f64> {
        let n = self.data.len();
        let d = self.hp.n_in;
        for t in 0..n {
            let (x, y, _) = self.data.get(t);
            self.snap_x[t * d..(t + 1) * d].copy_from_slice(x);
            self.snap_y[t] = y;
        }
        let sparse = self.sparse.as_mut()?;
        sparse
            .nlml(
                SparseObjective::Fitc,
                &self.hp,
                &self.z,
                self.post.m,
                &self.snap_x,
                &self.snap_y,
                n,
                self.jitter,
                None,
                None,
            )
            .ok()
    }

    /// Starts an optimisation on the `n` row-major samples (at most the window size).
    fn start_run(&mut self, x: Option<(&[f64], &[f64], usize)>) -> bool {
        let d = self.hp.n_in;
        let n = match x {
            Some((xs, ys, n)) => {
                let n = n.min(self.snap_y.len());
                self.snap_x[..n * d].copy_from_slice(&xs[..n * d]);
                self.snap_y[..n].copy_from_slice(&ys[..n]);
                n
            }
            None => {
                let n = self.data.len();
                for t in 0..n {
                    let (xt, yt, _) = self.data.get(t);
                    self.snap_x[t * d..(t + 1) * d].copy_from_slice(xt);
                    self.snap_y[t] = yt;
                }
                n
            }
        };
        if n < 2 * self.post.m.max(4) || self.post.m == 0 {
            return false;
        }
        self.n_snap = n;
        let np = self.hp.n_params();
        self.hp.to_params(&mut self.params[..np]);
        self.params[np..].copy_from_slice(&self.z);
        self.ncg.reset(&self.params);
        self.running = true;
        true
    }

    /// One NCG step (one FITC likelihood and gradient evaluation).
    fn advance(&mut self) -> NcgStatus {
        let d = self.hp.n_in;
        let (m, n) = (self.post.m, self.n_snap);
        let np = self.hp.n_params();
        if self.sparse.is_none() {
            self.sparse = Some(SparseWorkspace::new(self.data.capacity(), self.capacity, d));
        }
        let sparse = self.sparse.as_mut().expect("workspace");
        let trial = &mut self.trial_hp;
        let (sx, sy, jitter) = (&self.snap_x, &self.snap_y, self.jitter);
        let mut objective = |p: &[f64], g: &mut [f64]| {
            if p[..np].iter().any(|v| v.abs() > MAX_LOG) {
                return f64::NAN;
            }
            trial.set_params(&p[..np]);
            let (gt, gz) = g.split_at_mut(np);
            gz.fill(0.0);
            sparse
                .nlml(
                    SparseObjective::Fitc,
                    trial,
                    &p[np..],
                    m,
                    sx,
                    sy,
                    n,
                    jitter,
                    Some(gt),
                    Some(gz),
                )
                .unwrap_or(f64::NAN)
        };
        self.ncg.step(&mut objective)
    }

    /// Ends the optimisation: swaps its best point in if the likelihood improved.
    fn finish(&mut self, status: NcgStatus) -> LearnStatus {
        self.running = false;
        self.runs += 1;
        self.last = Some(OptimiseReport {
            initial_nlml: self.ncg.initial_value(),
            final_nlml: self.ncg.best_value(),
            iterations: self.ncg.iterations(),
            evaluations: self.ncg.evaluations(),
            status,
            points: self.n_snap,
        });
        let improved = self.ncg.best_value() < self.ncg.initial_value();
        if !improved {
            return LearnStatus::Kept;
        }
        let np = self.hp.n_params();
        let best = self.ncg.best();
        self.params.copy_from_slice(best);
        self.trial_hp.assign(&self.hp); // backup
        self.hp.set_params(&self.params[..np]);
        self.kernel.set_from(&self.hp);
        // Swap Z with the candidate (params[np..] receives the old Z).
        for (a, b) in self.z.iter_mut().zip(&mut self.params[np..]) {
            std::mem::swap(a, b);
        }
        if self.rebuild_from_buffer() {
            self.swaps += 1;
            return LearnStatus::Swapped;
        }
        // Revert.
        self.hp.assign(&self.trial_hp);
        self.kernel.set_from(&self.hp);
        for (a, b) in self.z.iter_mut().zip(&mut self.params[np..]) {
            std::mem::swap(a, b);
        }
        self.rebuild_from_buffer();
        LearnStatus::Kept
    }

    /// Ends the running optimisation now and swaps its best point in if it improved the
    /// likelihood (the explicit call; otherwise new values wait for the end of the run).
    pub fn apply_now(&mut self) -> LearnStatus {
        if !self.running {
            return LearnStatus::Kept;
        }
        let status = self.ncg.status();
        self.finish(status)
    }

    /// One step of incremental re-optimisation on the buffered samples: starts an
    /// optimisation of `Z` and the hyperparameters if none is running, else advances it
    /// by one FITC evaluation (`O(W M^2 + W M D)`); when it finishes with a better
    /// likelihood, swaps the result in and rebuilds the posterior from the buffer.
    /// Allocation-free.
    pub fn learn_step(&mut self) -> LearnStatus {
        if !self.running && !self.start_run(None) {
            return LearnStatus::NotEnoughData;
        }
        match self.advance() {
            NcgStatus::Running => LearnStatus::Running,
            s => self.finish(s),
        }
    }

    /// Runs a whole optimisation on `n` row-major samples (at most the window size;
    /// typically a subset of a batch), swapping the result in if it improved the
    /// likelihood. The posterior is rebuilt from the buffer; call
    /// [`FitcGp::fit_posterior`] afterwards to condition on the whole batch.
    pub fn optimise_on(&mut self, x: &[f64], y: &[f64], n: usize) -> Option<OptimiseReport> {
        if !self.start_run(Some((x, y, n))) {
            return None;
        }
        loop {
            let s = self.advance();
            if s != NcgStatus::Running {
                self.finish(s);
                return self.last.clone();
            }
        }
    }
}
