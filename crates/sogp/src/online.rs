//! The sparse online GP of Csato and Opper (2002) for one output (thesis 3.2.5,
//! Algorithm 3, with the exact update of `docs/algorithms.md`, "SOGP").
//!
//! The posterior is kept in the basis-vector (BV) representation (3.17)-(3.18):
//! `mu(x) = m(x) + k_B(x)^T alpha`, `var(x) = k(x, x) + k_B(x)^T C k_B(x)` (clamped at 0),
//! with `Q = K_B^{-1}` for the novelty (3.23)/(3.25). An update with `(x, y)`:
//!
//! 1. `q = (y - mu) / (sn^2 + s^2)`, `r = -1 / (sn^2 + s^2)` (3.20, Gaussian likelihood);
//! 2. `e_hat = Q k` (3.23), `gamma = k(x, x) - k^T e_hat` (3.25);
//! 3. `gamma < eps k(x, x)`: projected step, `s = C k + e_hat`, `alpha += q eta s`,
//!    `C += r eta s s^T` with `eta = 1 / (1 + gamma r)` (or 1, configurable);
//! 4. otherwise the full step (3.19), `s = [C k; 1]`, extending `alpha`, `C` and `Q`;
//! 5. beyond the capacity `M` the BV with the smallest score `alpha_j^2 / (Q_jj + C_jj)`
//!    is deleted (Algorithm 3, lines 12-13, in Csato's exact form).
//!
//! All matrices are preallocated for `M + 1` BVs; updates are symmetric (each pair is
//! computed once and written to both triangles) and `Q` is rebuilt from the BVs every
//! `rebuild_every` updates. `update` and `predict` allocate nothing.
//!
//! This is a building block: it takes normalised inputs of length `D` with finite values
//! and targets minus the prior mean, unchecked. The multi-output models ([`crate::Sogp`],
//! [`crate::Spgp`], [`crate::Gpr`]) validate, normalise and apply the prior.

use serde::{Deserialize, Serialize};

use crate::kernel::{Hyperparameters, SeKernel};
use crate::linalg;
use crate::rebuild::RebuildWork;
use crate::scratch::Scratch;
use crate::window::Window;

/// `gamma` below `GAMMA_MIN k(x, x)` is treated as zero (the point is in the BV span).
const GAMMA_MIN: f64 = 1e-10;
/// Lower bound of the predictive variance used in the update, relative to `k(x, x)`.
const S2_MIN: f64 = 1e-12;
/// A predictive variance below `-BREAKDOWN k(x, x)` is impossible in exact arithmetic:
/// the posterior has been corrupted by round-off and is rebuilt from the BVs and window.
const BREAKDOWN: f64 = 1e-6;

/// A share of the noise variance: a point whose novelty exceeds it is always informative.
const NOISE_SHARE: f64 = 1e-2;

/// The novelty below which a point is projected: `eps k(x, x)`, but never more than
/// `sn^2 / 100` (with a high signal-to-noise ratio a relative threshold alone would
/// discard points that carry much more than the noise level), and at least
/// `1e-10 k(x, x)`.
pub fn novelty_threshold(eps: f64, kss: f64, sn2: f64) -> f64 {
    (eps * kss).min(NOISE_SHARE * sn2).max(GAMMA_MIN * kss)
}

/// Which step an update took.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum StepKind {
    /// The point was added as a basis vector (3.19).
    Full,
    /// The point was projected onto the BV span (Algorithm 3, lines 4-7).
    Projected,
}

/// Settings of a [`SparseOnlineGp`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SogpSettings {
    /// Maximum number of basis vectors `M`.
    pub capacity: usize,
    /// Novelty threshold `eps` relative to `k(x, x)`.
    pub novelty: f64,
    /// Scale projected steps by `eta = 1 / (1 + gamma r)`.
    pub eta_scaling: bool,
    /// Rebuild `Q` every this many updates (0: never).
    pub rebuild_every: usize,
    /// Jitter `jitter * sf^2` for rebuilding `Q = (K_B + jitter sf^2 I)^{-1}`.
    pub jitter: f64,
    /// Recent samples kept for hyperparameter learning.
    pub window: usize,
}

/// Counters of a [`SparseOnlineGp`].
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct SogpCounters {
    /// Updates processed.
    pub updates: u64,
    /// Full steps (BV added).
    pub full_steps: u64,
    /// Projected steps.
    pub projected_steps: u64,
    /// BVs deleted.
    pub deletions: u64,
    /// Rebuilds of `Q` from the BVs.
    pub q_rebuilds: u64,
    /// Hyperparameter swaps (posterior rebuilt from BVs and window).
    pub swaps: u64,
    /// Rebuilds of the posterior after a numerical breakdown was detected.
    pub recoveries: u64,
}

/// One output of a sparse online GP on normalised inputs (targets minus the prior mean).
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct SparseOnlineGp {
    pub(crate) hp: Hyperparameters,
    pub(crate) kernel: SeKernel,
    pub(crate) settings: SogpSettings,
    /// Leading dimension `M + 1`.
    pub(crate) ld: usize,
    /// Current number of BVs.
    pub(crate) n: usize,
    /// BV inputs, row-major `(M + 1) x D`.
    pub(crate) bv: Vec<f64>,
    /// Residual target observed at each BV (for learning and rebuilds).
    pub(crate) bv_target: Vec<f64>,
    /// Sample id of each BV.
    pub(crate) bv_id: Vec<u64>,
    pub(crate) alpha: Vec<f64>,
    /// `C`, column-major `(M + 1) x (M + 1)`.
    pub(crate) c: Vec<f64>,
    /// `Q = K_B^{-1}`, column-major `(M + 1) x (M + 1)`.
    pub(crate) q: Vec<f64>,
    pub(crate) window: Window,
    pub(crate) counters: SogpCounters,
    pub(crate) since_rebuild: usize,
    /// Work vectors for `update`: `k`, `C k`, `e_hat`, `s`, `c_j`, `q_j`.
    #[serde(skip)]
    work: Vec<f64>,
    /// Work matrix for rebuilding `Q`.
    #[serde(skip)]
    work_matrix: Vec<f64>,
    #[serde(skip)]
    pub(crate) rebuild_work: RebuildWork,
    #[serde(skip)]
    scratch: Scratch,
}

impl SparseOnlineGp {
    /// An empty SOGP with hyperparameters `hp`.
    pub fn new(hp: Hyperparameters, settings: SogpSettings) -> Self {
        let ld = settings.capacity + 1;
        let d = hp.n_in;
        Self {
            kernel: hp.kernel(),
            window: Window::new(settings.window, d),
            hp,
            ld,
            n: 0,
            bv: vec![0.0; ld * d],
            bv_target: vec![0.0; ld],
            bv_id: vec![0; ld],
            alpha: vec![0.0; ld],
            c: vec![0.0; ld * ld],
            q: vec![0.0; ld * ld],
            counters: SogpCounters::default(),
            since_rebuild: 0,
            work: vec![0.0; 6 * ld],
            work_matrix: vec![0.0; ld * ld],
            rebuild_work: RebuildWork::new(ld, settings.window, d),
            scratch: Scratch::new(ld),
            settings,
        }
    }

    /// Sizes the buffers that are not serialised (after deserialisation).
    pub(crate) fn restore(&mut self) {
        let ld = self.ld;
        self.work.resize(6 * ld, 0.0);
        self.work_matrix.resize(ld * ld, 0.0);
        if !self.rebuild_work.fits(ld, self.settings.window) {
            self.rebuild_work = RebuildWork::new(ld, self.settings.window, self.hp.n_in);
        }
        self.scratch.ensure(ld);
    }

    /// The hyperparameters in use.
    pub fn hyperparameters(&self) -> &Hyperparameters {
        &self.hp
    }

    /// The settings.
    pub fn settings(&self) -> &SogpSettings {
        &self.settings
    }

    /// Counters.
    pub fn counters(&self) -> &SogpCounters {
        &self.counters
    }

    /// Current number of basis vectors.
    pub fn len(&self) -> usize {
        self.n
    }

    /// Whether there is no basis vector.
    pub fn is_empty(&self) -> bool {
        self.n == 0
    }

    /// The capacity `M`.
    pub fn capacity(&self) -> usize {
        self.settings.capacity
    }

    /// The BV inputs, row-major `n x D`.
    pub fn basis_vectors(&self) -> &[f64] {
        &self.bv[..self.n * self.hp.n_in]
    }

    /// `alpha` (3.17).
    pub fn alpha(&self) -> &[f64] {
        &self.alpha[..self.n]
    }

    /// `C` (3.18) as a dense column-major `n x n` matrix.
    pub fn c_matrix(&self) -> Vec<f64> {
        self.block(&self.c)
    }

    /// `Q = K_B^{-1}` as a dense column-major `n x n` matrix.
    pub fn q_matrix(&self) -> Vec<f64> {
        self.block(&self.q)
    }

    fn block(&self, a: &[f64]) -> Vec<f64> {
        let n = self.n;
        let mut out = vec![0.0; n * n];
        for j in 0..n {
            out[j * n..(j + 1) * n].copy_from_slice(&a[j * self.ld..j * self.ld + n]);
        }
        out
    }

    /// The recent samples kept for learning.
    pub fn window(&self) -> &Window {
        &self.window
    }

    /// Posterior mean of the residual at the normalised input `x`, `O(M D)`, no scratch.
    pub fn predict_mean(&self, x: &[f64]) -> f64 {
        let d = self.hp.n_in;
        let mut mu = 0.0;
        for i in 0..self.n {
            mu += self.alpha[i] * self.kernel.eval(&self.bv[i * d..(i + 1) * d], x);
        }
        mu
    }

    /// Posterior mean of the residual and latent variance (never negative) at `x`,
    /// `O(M^2 + M D)`, allocation-free.
    pub fn predict(&self, x: &[f64]) -> (f64, f64) {
        let n = self.n;
        self.scratch.with(self.ld, |k| {
            self.kernel.cross(&self.bv, n, x, k);
            let mu = linalg::dot(&k[..n], &self.alpha[..n]);
            let var = self.kernel.diag() + linalg::quadratic_form(&self.c, self.ld, n, k);
            (mu, var.max(0.0))
        })
    }

    /// Processes one sample: normalised input `x`, target minus prior mean `y`, with the
    /// step chosen by the novelty rule and deletion beyond the capacity.
    pub fn update(&mut self, x: &[f64], y: f64) -> StepKind {
        self.update_inner(x, y, None)
    }

    /// As [`SparseOnlineGp::update`] with the step forced and no deletion (for tests of
    /// the update algebra).
    pub fn update_forced(&mut self, x: &[f64], y: f64, step: StepKind) -> StepKind {
        self.update_inner(x, y, Some(step))
    }

    /// Computes `k = k_B(x)` and `C k` into the work vectors; returns `(k^T alpha,
    /// k(x, x) + k^T C k)`.
    fn project(&mut self, x: &[f64]) -> (f64, f64) {
        let (n, ld) = (self.n, self.ld);
        let (k, rest) = self.work.split_at_mut(ld);
        let ck = &mut rest[..ld];
        self.kernel.cross(&self.bv, n, x, k);
        linalg::matvec(&self.c, ld, n, k, ck);
        (
            linalg::dot(&k[..n], &self.alpha[..n]),
            self.kernel.diag() + linalg::dot(&k[..n], &ck[..n]),
        )
    }

    fn update_inner(&mut self, x: &[f64], y: f64, forced: Option<StepKind>) -> StepKind {
        let kss = self.kernel.diag();
        let (mut mu, mut s2_raw) = self.project(x);
        // A negative predictive variance is impossible in exact arithmetic: the posterior
        // has been corrupted by round-off. Rebuild it from the BVs and window.
        if self.n > 0 && !(s2_raw >= -BREAKDOWN * kss && mu.is_finite()) && self.rebuild_posterior()
        {
            self.counters.recoveries += 1;
            (mu, s2_raw) = self.project(x);
        }
        let n = self.n;
        let ld = self.ld;
        let sn2 = self.hp.noise_variance();
        let (k, rest) = self.work.split_at_mut(ld);
        let (ck, rest) = rest.split_at_mut(ld);
        let (e_hat, rest) = rest.split_at_mut(ld);
        let (s, _) = rest.split_at_mut(ld);
        // (3.23), (3.25)
        linalg::matvec(&self.q, ld, n, k, e_hat);
        let mut gamma = kss - linalg::dot(&k[..n], &e_hat[..n]);
        if gamma < GAMMA_MIN * kss {
            gamma = 0.0;
        }
        // The posterior variance is at least the novelty (what the BVs cannot explain);
        // enforcing it keeps eta = 1 / (1 + gamma r) bounded under round-off.
        let s2 = s2_raw.max(gamma).max(S2_MIN * kss);
        // (3.20) for a Gaussian likelihood.
        let denom = sn2 + s2;
        let qn = (y - mu) / denom;
        let rn = -1.0 / denom;
        let threshold = novelty_threshold(self.settings.novelty, kss, sn2);
        let full = match forced {
            Some(StepKind::Full) => gamma > 0.0,
            Some(StepKind::Projected) => n == 0,
            None => gamma >= threshold || n == 0,
        };
        self.counters.updates += 1;
        let id = self.counters.updates;
        self.window.push(x, y, id);
        let kind = if full {
            // (3.19): s = [C k; 1], alpha = [alpha; 0] + q s, C = [C 0; 0 0] + r s s^T.
            s[..n].copy_from_slice(&ck[..n]);
            s[n] = 1.0;
            let m = n + 1;
            self.alpha[n] = 0.0;
            for j in 0..m {
                self.c[n + j * ld] = 0.0;
                self.c[j + n * ld] = 0.0;
                self.q[n + j * ld] = 0.0;
                self.q[j + n * ld] = 0.0;
            }
            for (a, sv) in self.alpha[..m].iter_mut().zip(&s[..m]) {
                *a += qn * sv;
            }
            linalg::sym_rank1(&mut self.c, ld, m, rn, s);
            // Q = [Q 0; 0 0] + (1/gamma) [e_hat; -1][e_hat; -1]^T
            e_hat[n] = -1.0;
            linalg::sym_rank1(&mut self.q, ld, m, 1.0 / gamma, e_hat);
            let d = self.hp.n_in;
            self.bv[n * d..m * d].copy_from_slice(x);
            self.bv_target[n] = y;
            self.bv_id[n] = id;
            self.n = m;
            self.counters.full_steps += 1;
            StepKind::Full
        } else {
            // Projected step: s = C k + e_hat, eta = 1 / (1 + gamma r).
            for i in 0..n {
                s[i] = ck[i] + e_hat[i];
            }
            let eta = if self.settings.eta_scaling {
                1.0 / (1.0 + gamma * rn)
            } else {
                1.0
            };
            for (a, sv) in self.alpha[..n].iter_mut().zip(&s[..n]) {
                *a += qn * eta * sv;
            }
            linalg::sym_rank1(&mut self.c, ld, n, rn * eta, s);
            self.counters.projected_steps += 1;
            StepKind::Projected
        };
        if forced.is_none() {
            while self.n > self.settings.capacity {
                let j = self.least_informative();
                self.delete(j);
            }
            self.since_rebuild += 1;
            if self.settings.rebuild_every > 0 && self.since_rebuild >= self.settings.rebuild_every
            {
                self.rebuild_q();
            }
        }
        kind
    }

    /// The BV with the smallest score `alpha_j^2 / (Q_jj + C_jj)`.
    pub fn least_informative(&self) -> usize {
        let ld = self.ld;
        let mut best = 0;
        let mut best_score = f64::INFINITY;
        for j in 0..self.n {
            let den = self.q[j + j * ld] + self.c[j + j * ld];
            let score = if den > 0.0 {
                self.alpha[j] * self.alpha[j] / den
            } else {
                f64::INFINITY
            };
            if score < best_score {
                best_score = score;
                best = j;
            }
        }
        best
    }

    /// Deletes basis vector `j` (Csato and Opper's exact deletion; BV `n - 1` takes its
    /// place). With `a* = alpha_j`, `c* = C_jj`, `q* = Q_jj` and `c`, `q` column `j`
    /// without entry `j`:
    /// `alpha <- alpha - (q + c) a* / (q* + c*)`,
    /// `C <- C + q q^T / q* - (q + c)(q + c)^T / (q* + c*)`, `Q <- Q - q q^T / q*`.
    pub fn delete(&mut self, j: usize) {
        let n = self.n;
        if j >= n {
            return;
        }
        let ld = self.ld;
        let d = self.hp.n_in;
        let last = n - 1;
        if j != last {
            self.alpha.swap(j, last);
            self.bv_target.swap(j, last);
            self.bv_id.swap(j, last);
            for t in 0..d {
                self.bv.swap(j * d + t, last * d + t);
            }
            linalg::swap_sym(&mut self.c, ld, n, j, last);
            linalg::swap_sym(&mut self.q, ld, n, j, last);
        }
        let a_star = self.alpha[last];
        let c_star = self.c[last + last * ld];
        let q_star = self.q[last + last * ld];
        let (cv, rest) = self.work[4 * ld..].split_at_mut(ld);
        let qv = &mut rest[..ld];
        cv[..last].copy_from_slice(&self.c[last * ld..last * ld + last]);
        qv[..last].copy_from_slice(&self.q[last * ld..last * ld + last]);
        let den = q_star + c_star;
        for i in 0..last {
            self.alpha[i] -= (qv[i] + cv[i]) * a_star / den;
        }
        // Whole columns (contiguous); `(q_i q_k)` and `(p_i p_k)` are the same numbers for
        // `(i, k)` and `(k, i)`, so both matrices stay exactly symmetric.
        let (inv_q, inv_den) = (1.0 / q_star, 1.0 / den);
        for k in 0..last {
            let (qk, pk) = (qv[k], qv[k] + cv[k]);
            let ccol = &mut self.c[k * ld..k * ld + last];
            let qcol = &mut self.q[k * ld..k * ld + last];
            for i in 0..last {
                let (qi, pi) = (qv[i], qv[i] + cv[i]);
                let qq = (qi * qk) * inv_q;
                ccol[i] += qq - (pi * pk) * inv_den;
                qcol[i] -= qq;
            }
        }
        self.n = last;
        self.counters.deletions += 1;
    }

    /// Recomputes `Q = (K_B + jitter sf^2 I)^{-1}` from the BVs (raising the jitter
    /// tenfold up to four times if the factorisation fails, else keeping the old `Q`).
    pub fn rebuild_q(&mut self) {
        self.since_rebuild = 0;
        let (n, ld, d) = (self.n, self.ld, self.hp.n_in);
        let sf2 = self.kernel.diag();
        let mut jitter = self.settings.jitter;
        for _ in 0..5 {
            let a = &mut self.work_matrix;
            for j in 0..n {
                let bj = &self.bv[j * d..(j + 1) * d];
                a[j + j * ld] = sf2 * (1.0 + jitter);
                for i in j + 1..n {
                    a[i + j * ld] = self.kernel.eval(&self.bv[i * d..(i + 1) * d], bj);
                }
            }
            if linalg::cholesky(a, ld, n) {
                linalg::inverse_from_cholesky(a, ld, n, &mut self.q, ld);
                self.counters.q_rebuilds += 1;
                return;
            }
            jitter = (jitter * 10.0).max(1e-10);
        }
    }

    /// Symmetrises `C` and `Q` (both are kept symmetric by construction; this removes
    /// any drift after deserialisation of hand-edited state).
    pub fn symmetrise(&mut self) {
        linalg::symmetrise(&mut self.c, self.ld, self.n);
        linalg::symmetrise(&mut self.q, self.ld, self.n);
    }
}
