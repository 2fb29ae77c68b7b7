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

use crate::cholesky;
use crate::error::{GpError, Result, at_most, invalid_model, max_abs};
use crate::kernel::{Hyperparameters, KernelKind, SeKernel};
use crate::limits::{
    MAX_CAPACITY, MAX_HYPERPARAMETER, MAX_JITTER, MAX_MAGNITUDE, MAX_NOVELTY, MAX_STATE,
    MAX_WINDOW, check_counts,
};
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
/// Work of the slice of a posterior recovery that each update runs, in approximate
/// floating-point operations (about the default hyperparameter step).
pub(crate) const RECOVERY_STEP_FLOPS: u64 = 100_000;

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
    /// The point was refused: it would have made `alpha`, `C` or `Q` non-finite or
    /// larger than [`MAX_STATE`]; nothing changed.
    Refused,
    /// The posterior is being rebuilt after a numerical breakdown (see
    /// [`SparseOnlineGp::update`]): the point joined the window and is learned on the
    /// rebuilt posterior.
    Deferred,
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

/// What [`SparseOnlineGp::prepare`] computed for the sample being learned, and the
/// bounds on `|C|` and `|Q|` after it (the work vectors hold `k`, `C k`, `e_hat`, `s`).
#[derive(Debug, Clone, Copy, Default)]
pub(crate) struct Plan {
    /// Whether a sample was prepared (and not yet committed).
    ready: bool,
    /// A forced step ([`SparseOnlineGp::update_forced`]): no deletion, no rebuild.
    forced: bool,
    full: bool,
    qn: f64,
    rn: f64,
    gamma: f64,
    eta: f64,
    /// Predictive mean of the residual and latent variance at the sample (before it).
    pub(crate) mu: f64,
    pub(crate) var: f64,
    /// Upper bounds of `max |C_ij|` and `max |Q_ij|` after the update (and deletion).
    mag_c: f64,
    mag_q: f64,
    /// The posterior is broken or being rebuilt: the sample only joins the window.
    deferred: bool,
    /// ... and this sample found the breakdown: its commit starts the recovery.
    start_recovery: bool,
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
    /// Upper bounds of `max |C_ij|` and `max |Q_ij|` over the `n x n` blocks, kept up to
    /// date by every update (conservatively) and recomputed exactly by rebuilds, loads
    /// and whenever a bound would exceed [`MAX_STATE`].
    #[serde(skip)]
    pub(crate) mag_c: f64,
    #[serde(skip)]
    pub(crate) mag_q: f64,
    /// The prepared update.
    #[serde(skip)]
    pub(crate) plan: Plan,
    /// The id of the sample a resumable swap learns again (see
    /// [`SparseOnlineGp::swap_resume`]) while it does: that sample is neither counted
    /// nor added to the window a second time.
    #[serde(skip)]
    pub(crate) replay_id: Option<u64>,
}

impl SparseOnlineGp {
    /// An empty SOGP with hyperparameters `hp`. The settings are the caller's
    /// responsibility (the multi-output models check them against
    /// [`crate::limits`] first); a capacity of `usize::MAX` panics.
    pub fn new(hp: Hyperparameters, settings: SogpSettings) -> Self {
        let ld = settings
            .capacity
            .checked_add(1)
            .expect("SOGP capacity + 1 overflows");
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
            mag_c: 0.0,
            mag_q: 0.0,
            plan: Plan::default(),
            replay_id: None,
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
        self.rescan();
        self.plan = Plan::default();
    }

    /// Recomputes the bounds `mag_c`, `mag_q` exactly, `O(M^2)`.
    pub(crate) fn rescan(&mut self) {
        self.mag_c = block_max_abs(&self.c, self.ld, self.n);
        self.mag_q = block_max_abs(&self.q, self.ld, self.n);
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
            // Summed in the order of `predict_mean`, so that both give the same bits.
            let mu = k[..n]
                .iter()
                .zip(&self.alpha[..n])
                .fold(0.0, |s, (k, a)| s + a * k);
            let var = self.kernel.diag() + linalg::quadratic_form(&self.c, self.ld, n, k);
            (mu, var.max(0.0))
        })
    }

    /// Processes one sample: normalised input `x`, target minus prior mean `y`, with the
    /// step chosen by the novelty rule and deletion beyond the capacity. A sample that
    /// would make `alpha`, `C` or `Q` non-finite or larger than [`MAX_STATE`] changes
    /// nothing and returns [`StepKind::Refused`] (see [`SparseOnlineGp::try_update`]).
    pub fn update(&mut self, x: &[f64], y: f64) -> StepKind {
        self.try_update(x, y).unwrap_or(StepKind::Refused)
    }

    /// As [`SparseOnlineGp::update`], with the refusal as an error
    /// ([`GpError::NonFiniteUpdate`] naming the quantity, output 0). Allocation-free.
    pub fn try_update(&mut self, x: &[f64], y: f64) -> Result<StepKind> {
        self.prepare(x, y, None)
            .map_err(|field| GpError::NonFiniteUpdate { output: 0, field })?;
        Ok(self.commit(x, y))
    }

    /// As [`SparseOnlineGp::update`] with the step forced and no deletion (for tests of
    /// the update algebra).
    pub fn update_forced(&mut self, x: &[f64], y: f64, step: StepKind) -> StepKind {
        if self.prepare(x, y, Some(step)).is_err() {
            return StepKind::Refused;
        }
        self.commit(x, y)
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

    /// First half of an update: computes everything the update of `alpha`, `C`, `Q`
    /// (and a deletion beyond the capacity) needs and checks, in `O(M)` beyond the
    /// projection, that nothing it writes can be non-finite or exceed [`MAX_STATE`]
    /// (with the tracked bounds on `|C|` and `|Q|`, recomputed exactly if they come
    /// close). Changes nothing but the work vectors and the plan, except that a broken
    /// posterior (negative predictive variance) is first rebuilt from the BVs and
    /// window, as before. Returns the quantity that would overflow.
    pub(crate) fn prepare(
        &mut self,
        x: &[f64],
        y: f64,
        forced: Option<StepKind>,
    ) -> std::result::Result<(), &'static str> {
        self.plan.ready = false;
        let kss = self.kernel.diag();
        let (mut mu, mut s2_raw) = self.project(x);
        // A negative predictive variance is impossible in exact arithmetic: the posterior
        // has been corrupted by round-off. It is rebuilt from the BVs and window, in
        // bounded slices that this and the following updates run (their samples join
        // the window and are learned again on the rebuilt posterior); forced steps and
        // samples learned again by a rebuild rebuild it at once.
        let breakdown = self.n > 0 && !(s2_raw >= -BREAKDOWN * kss && mu.is_finite());
        let recovering = self.rebuild_work.recovering();
        if forced.is_none() && self.replay_id.is_none() && (breakdown || recovering) {
            let var = if s2_raw.is_finite() {
                s2_raw.max(0.0)
            } else {
                0.0
            };
            self.plan = Plan {
                ready: true,
                deferred: true,
                start_recovery: !recovering,
                mu: if mu.is_finite() { mu } else { 0.0 },
                var,
                ..Plan::default()
            };
            return Ok(());
        }
        if breakdown && self.rebuild_posterior() {
            self.counters.recoveries += 1;
            (mu, s2_raw) = self.project(x);
        }
        if !(mu.is_finite() && s2_raw.is_finite()) {
            return Err("alpha");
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
            Some(StepKind::Refused | StepKind::Deferred) => return Err("alpha"),
            None => gamma >= threshold || n == 0,
        };
        if !(gamma.is_finite() && qn.is_finite() && rn.is_finite()) {
            return Err("alpha");
        }
        if full && n >= ld {
            // No free slot (after forced full steps beyond the capacity).
            return Err("bv");
        }
        let mut plan = Plan {
            ready: true,
            deferred: false,
            start_recovery: false,
            forced: forced.is_some(),
            full,
            qn,
            rn,
            gamma,
            eta: 1.0,
            mu,
            var: s2_raw.max(0.0),
            mag_c: 0.0,
            mag_q: 0.0,
        };
        if full {
            // s = [C k; 1], e = [e_hat; -1] (as the commit uses them).
            s[..n].copy_from_slice(&ck[..n]);
            s[n] = 1.0;
            e_hat[n] = -1.0;
            let inv_gamma = 1.0 / gamma;
            let smax = max_abs(&s[..=n]);
            let emax = max_abs(&e_hat[..=n]);
            if !(inv_gamma.is_finite() && smax.is_finite() && emax.is_finite()) {
                return Err("q");
            }
            // alpha = [alpha; 0] + q s, exactly as committed.
            let mut amax = 0.0f64;
            for i in 0..=n {
                let a0 = if i < n { self.alpha[i] } else { 0.0 };
                let a = a0 + qn * s[i];
                if !at_most(a.abs(), MAX_STATE) {
                    return Err("alpha");
                }
                amax = amax.max(a.abs());
            }
            plan.mag_c = self.bound_c(rn.abs() * smax * smax)?;
            plan.mag_q = self.bound_q(inv_gamma * emax * emax)?;
            if forced.is_none() && n + 1 > self.settings.capacity {
                self.plan_deletion(&mut plan, inv_gamma, amax)?;
            }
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
            let smax = max_abs(&s[..n]);
            if !(eta.is_finite() && smax.is_finite()) {
                return Err("c");
            }
            for (a, sv) in self.alpha[..n].iter().zip(&s[..n]) {
                if !at_most((a + qn * eta * sv).abs(), MAX_STATE) {
                    return Err("alpha");
                }
            }
            plan.eta = eta;
            plan.mag_c = self.bound_c((rn * eta).abs() * smax * smax)?;
            plan.mag_q = self.mag_q;
        }
        self.plan = plan;
        Ok(())
    }

    /// The bound on `|C|` after adding at most `inc` to every entry, rescanning `C` if
    /// the tracked bound comes close to [`MAX_STATE`].
    fn bound_c(&mut self, inc: f64) -> std::result::Result<f64, &'static str> {
        if !at_most(up(self.mag_c + inc), MAX_STATE) {
            self.mag_c = block_max_abs(&self.c, self.ld, self.n);
        }
        let b = up(self.mag_c + inc);
        if b <= MAX_STATE { Ok(b) } else { Err("c") }
    }

    /// As [`SparseOnlineGp::bound_c`] for `Q`.
    fn bound_q(&mut self, inc: f64) -> std::result::Result<f64, &'static str> {
        if !at_most(up(self.mag_q + inc), MAX_STATE) {
            self.mag_q = block_max_abs(&self.q, self.ld, self.n);
        }
        let b = up(self.mag_q + inc);
        if b <= MAX_STATE { Ok(b) } else { Err("q") }
    }

    /// For a full step at capacity: finds the BV the commit will delete (the same
    /// arithmetic as [`SparseOnlineGp::least_informative`] on the state after the
    /// step, computed entry by entry without writing it) and adds the deletion's
    /// increments to the bounds, `O(M)`.
    fn plan_deletion(
        &self,
        plan: &mut Plan,
        inv_gamma: f64,
        amax: f64,
    ) -> std::result::Result<(), &'static str> {
        let (n, ld) = (self.n, self.ld);
        let m = n + 1;
        let (_, rest) = self.work.split_at(ld);
        let (_, rest) = rest.split_at(ld);
        let (e, rest) = rest.split_at(ld);
        let s = &rest[..ld];
        let (qn, rn) = (plan.qn, plan.rn);
        // Entries of alpha, C and Q after the full step (the new row and column `n` were
        // zeroed before the rank-one updates).
        let alpha_after = |i: usize| (if i < n { self.alpha[i] } else { 0.0 }) + qn * s[i];
        let c_after = |i: usize, j: usize| {
            let base = if i < n && j < n {
                self.c[i + j * ld]
            } else {
                0.0
            };
            base + rn * (s[i] * s[j])
        };
        let q_after = |i: usize, j: usize| {
            let base = if i < n && j < n {
                self.q[i + j * ld]
            } else {
                0.0
            };
            base + inv_gamma * (e[i] * e[j])
        };
        let mut best = 0;
        let mut best_score = f64::INFINITY;
        for j in 0..m {
            let den = q_after(j, j) + c_after(j, j);
            let a = alpha_after(j);
            let score = if den > 0.0 {
                a * a / den
            } else {
                f64::INFINITY
            };
            if score < best_score {
                best_score = score;
                best = j;
            }
        }
        let a_star = alpha_after(best);
        let q_star = q_after(best, best);
        let den = q_star + c_after(best, best);
        let (inv_q, inv_den) = (1.0 / q_star, 1.0 / den);
        let (mut qmax, mut pmax) = (0.0f64, 0.0f64);
        for i in (0..m).filter(|&i| i != best) {
            let (qi, ci) = (q_after(i, best), c_after(i, best));
            qmax = qmax.max(qi.abs());
            pmax = pmax.max((qi + ci).abs());
        }
        let dq = qmax * qmax * inv_q.abs();
        let dc = dq + pmax * pmax * inv_den.abs();
        let da = pmax * a_star.abs() * inv_den.abs();
        let (mag_c, mag_q, mag_a) = (up(plan.mag_c + dc), up(plan.mag_q + dq), up(amax + da));
        if !at_most(mag_a, MAX_STATE) {
            return Err("alpha");
        }
        if !at_most(mag_c, MAX_STATE) {
            return Err("c");
        }
        if !at_most(mag_q, MAX_STATE) {
            return Err("q");
        }
        plan.mag_c = mag_c;
        plan.mag_q = mag_q;
        Ok(())
    }

    /// Second half of an update: applies the step [`SparseOnlineGp::prepare`] planned
    /// (the arithmetic of the update as it always was), the deletion beyond the capacity
    /// and the periodic rebuild of `Q`.
    pub(crate) fn commit(&mut self, x: &[f64], y: f64) -> StepKind {
        let plan = self.plan;
        debug_assert!(plan.ready, "commit without prepare");
        self.plan.ready = false;
        let n = self.n;
        let ld = self.ld;
        let (_, rest) = self.work.split_at_mut(ld);
        let (_, rest) = rest.split_at_mut(ld);
        let (e_hat, rest) = rest.split_at_mut(ld);
        let (s, _) = rest.split_at_mut(ld);
        let (qn, rn) = (plan.qn, plan.rn);
        if plan.deferred {
            self.counters.updates += 1;
            let id = self.counters.updates;
            self.window.push(x, y, id);
            if plan.start_recovery {
                self.rebuild_work.start_recovery(&self.hp);
            }
            self.advance_job(None, RECOVERY_STEP_FLOPS);
            return StepKind::Deferred;
        }
        let id = match self.replay_id {
            Some(id) => id,
            None => {
                self.counters.updates += 1;
                let id = self.counters.updates;
                self.window.push(x, y, id);
                id
            }
        };
        let kind = if plan.full {
            // (3.19): s = [C k; 1], alpha = [alpha; 0] + q s, C = [C 0; 0 0] + r s s^T.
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
            linalg::sym_rank1(&mut self.q, ld, m, 1.0 / plan.gamma, e_hat);
            let d = self.hp.n_in;
            self.bv[n * d..m * d].copy_from_slice(x);
            self.bv_target[n] = y;
            self.bv_id[n] = id;
            self.n = m;
            self.counters.full_steps += 1;
            StepKind::Full
        } else {
            // Projected step: s = C k + e_hat, eta = 1 / (1 + gamma r).
            let eta = plan.eta;
            for (a, sv) in self.alpha[..n].iter_mut().zip(&s[..n]) {
                *a += qn * eta * sv;
            }
            linalg::sym_rank1(&mut self.c, ld, n, rn * eta, s);
            self.counters.projected_steps += 1;
            StepKind::Projected
        };
        self.mag_c = plan.mag_c;
        self.mag_q = plan.mag_q;
        if !plan.forced {
            let mut deletions = 0;
            while self.n > self.settings.capacity {
                let j = self.least_informative();
                self.delete_inner(j);
                deletions += 1;
            }
            if deletions > 1 {
                // Only one deletion was planned (a model loaded over its capacity).
                self.rescan();
            }
            self.since_rebuild += 1;
            if self.settings.rebuild_every > 0 && self.since_rebuild >= self.settings.rebuild_every
            {
                // Only the periodic rebuild restarts the count: the outputs' rebuilds
                // are spread over the period (`Sogp::new`), and a recovery or a swap in
                // between must not move one onto another's tick.
                self.since_rebuild = 0;
                self.rebuild_q();
            }
        }
        if self.replay_id.is_none() && self.rebuild_work.replay_pending() {
            // A rebuild replaced the posterior: learn the samples that came meanwhile
            // again, a slice per update.
            self.advance_job(None, RECOVERY_STEP_FLOPS);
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
    /// A deletion that would make a value non-finite or larger than [`MAX_STATE`] (a
    /// non-positive `q*` or `q* + c*` of a broken posterior) is undone (this direct call
    /// copies the state; the deletions of `update` are checked before they are made);
    /// returns whether it was made.
    pub fn delete(&mut self, j: usize) -> bool {
        if j >= self.n {
            return false;
        }
        let saved = self.clone();
        self.delete_inner(j);
        self.rescan();
        let ok = self.mag_c <= MAX_STATE
            && self.mag_q <= MAX_STATE
            && max_abs(&self.alpha[..self.n]) <= MAX_STATE;
        if !ok {
            *self = saved;
            self.rescan();
        }
        ok
    }

    /// [`SparseOnlineGp::delete`] without checks (the update planned it).
    fn delete_inner(&mut self, j: usize) {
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
    /// tenfold up to four times if the factorisation fails, else keeping the old `Q`;
    /// the old `Q` is also kept if the new one is not finite or exceeds [`MAX_STATE`]).
    pub fn rebuild_q(&mut self) {
        let (n, ld, d) = (self.n, self.ld, self.hp.n_in);
        if !self.rebuild_work.fits(ld, self.settings.window) {
            self.rebuild_work = RebuildWork::new(ld, self.settings.window, d);
        }
        let sf2 = self.kernel.diag();
        let mut jitter = self.settings.jitter;
        // The lower triangle of K_B once into `qt` (overwritten by the inverse only after
        // a factorisation succeeded), so that a retry with more jitter costs one
        // factorisation, not `M^2 / 2` kernel evaluations again.
        let kb = &mut self.rebuild_work.qt;
        for j in 0..n {
            let bj = &self.bv[j * d..(j + 1) * d];
            for i in j + 1..n {
                kb[i + j * ld] = self.kernel.eval(&self.bv[i * d..(i + 1) * d], bj);
            }
        }
        for _ in 0..5 {
            let (a, kb) = (&mut self.work_matrix, &self.rebuild_work.qt);
            for j in 0..n {
                a[j + j * ld] = sf2 * (1.0 + jitter);
                a[j * ld + j + 1..j * ld + n].copy_from_slice(&kb[j * ld + j + 1..j * ld + n]);
            }
            if cholesky::factor(a, ld, n) {
                let qt = &mut self.rebuild_work.qt;
                cholesky::inverse(a, ld, n, qt, ld);
                let mag = block_max_abs(qt, ld, n);
                if !at_most(mag, MAX_STATE) {
                    return;
                }
                for j in 0..n {
                    self.q[j * ld..j * ld + n].copy_from_slice(&qt[j * ld..j * ld + n]);
                }
                self.mag_q = mag;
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

    /// Checks a loaded SOGP: shapes consistent with `n_in` and the settings, counts
    /// within the capacity, every number finite and within its bound, `C` and `Q`
    /// symmetric, `Q` positive definite. `path` names it in errors.
    pub(crate) fn validate(&self, path: &str, n_in: usize) -> Result<()> {
        let f = |field: &str| format!("{path}.{field}");
        check_hyperparameters(&f("hp"), &self.hp, n_in)?;
        if self.kernel != self.hp.kernel() {
            return Err(invalid_model(
                f("kernel"),
                "does not match the hyperparameters `hp`",
            ));
        }
        let st = &self.settings;
        if st.capacity == 0 || st.capacity > MAX_CAPACITY {
            return Err(invalid_model(
                f("settings.capacity"),
                format!("{} is not in 1..=MAX_CAPACITY", st.capacity),
            ));
        }
        if st.window > MAX_WINDOW {
            return Err(invalid_model(
                f("settings.window"),
                format!("{} is above MAX_WINDOW", st.window),
            ));
        }
        if !(st.novelty.is_finite() && (0.0..=MAX_NOVELTY).contains(&st.novelty)) {
            return Err(invalid_model(
                f("settings.novelty"),
                format!("{} is not in 0..=MAX_NOVELTY", st.novelty),
            ));
        }
        if !(st.jitter.is_finite() && (0.0..=MAX_JITTER).contains(&st.jitter)) {
            return Err(invalid_model(
                f("settings.jitter"),
                format!("{} is not in 0..=MAX_JITTER", st.jitter),
            ));
        }
        let ld = st.capacity + 1;
        if self.ld != ld {
            return Err(invalid_model(
                f("ld"),
                format!("is {}, expected capacity + 1 = {ld}", self.ld),
            ));
        }
        if self.n > st.capacity {
            return Err(invalid_model(
                f("n"),
                format!(
                    "{} basis vectors exceed the capacity {}",
                    self.n, st.capacity
                ),
            ));
        }
        let d = n_in;
        for (field, got, expected) in [
            ("bv", self.bv.len(), ld * d),
            ("bv_target", self.bv_target.len(), ld),
            ("bv_id", self.bv_id.len(), ld),
            ("alpha", self.alpha.len(), ld),
            ("c", self.c.len(), ld * ld),
            ("q", self.q.len(), ld * ld),
        ] {
            if got != expected {
                return Err(invalid_model(
                    f(field),
                    format!("has {got} values, expected {expected}"),
                ));
            }
        }
        for (field, v, limit) in [
            ("bv", &self.bv, MAX_MAGNITUDE),
            ("bv_target", &self.bv_target, MAX_MAGNITUDE),
            ("alpha", &self.alpha, MAX_STATE),
            ("c", &self.c, MAX_STATE),
            ("q", &self.q, MAX_STATE),
        ] {
            check_bounded(&f(field), v, limit)?;
        }
        self.window
            .validate(&f("window"), d, st.window, MAX_MAGNITUDE)?;
        let c = &self.counters;
        check_counts(
            path,
            &[
                ("counters.updates", c.updates),
                ("counters.full_steps", c.full_steps),
                ("counters.projected_steps", c.projected_steps),
                ("counters.deletions", c.deletions),
                ("counters.q_rebuilds", c.q_rebuilds),
                ("counters.swaps", c.swaps),
                ("counters.recoveries", c.recoveries),
                ("since_rebuild", self.since_rebuild as u64),
            ],
        )?;
        let n = self.n;
        for (field, a) in [("c", &self.c), ("q", &self.q)] {
            check_symmetric(&f(field), a, ld, n)?;
        }
        if n > 0 {
            let mut l = vec![0.0; n * n];
            for j in 0..n {
                l[j * n..(j + 1) * n].copy_from_slice(&self.q[j * ld..j * ld + n]);
            }
            if !cholesky::factor(&mut l, n, n) {
                return Err(invalid_model(f("q"), "Q = K_B^-1 is not positive definite"));
            }
        }
        Ok(())
    }
}

/// `v` rounded up by a few ulps, so that a tracked bound stays an upper bound of the
/// quantities whose increments it adds (each computed with round-off) and grows even by
/// increments below its ulp.
#[inline]
fn up(v: f64) -> f64 {
    v * (1.0 + 4.0 * f64::EPSILON)
}

/// `max |a_ij|` over the `n x n` block (`+inf` if an entry is not finite).
pub(crate) fn block_max_abs(a: &[f64], ld: usize, n: usize) -> f64 {
    let mut m = 0.0f64;
    for j in 0..n {
        m = m.max(max_abs(&a[j * ld..j * ld + n]));
    }
    m
}

/// Checks that every entry of `v` is finite and at most `limit` in magnitude.
pub(crate) fn check_bounded(field: &str, v: &[f64], limit: f64) -> Result<()> {
    if let Some(i) = v.iter().position(|a| !at_most(a.abs(), limit)) {
        return Err(invalid_model(
            format!("{field}[{i}]"),
            format!("{} is not finite or above {limit:e}", v[i]),
        ));
    }
    Ok(())
}

/// Checks that the `n x n` block of `a` is symmetric (to round-off).
pub(crate) fn check_symmetric(field: &str, a: &[f64], ld: usize, n: usize) -> Result<()> {
    for j in 0..n {
        for i in j + 1..n {
            let (u, v) = (a[i + j * ld], a[j + i * ld]);
            if (u - v).abs() > 1e-9 * u.abs().max(v.abs()) {
                return Err(invalid_model(
                    field,
                    format!("is not symmetric: ({i}, {j}) = {u}, ({j}, {i}) = {v}"),
                ));
            }
        }
    }
    Ok(())
}

/// Whether `hp` has `n_in` inputs, the right number of lengthscales and a finite
/// positive kernel and noise (allocation-free form of [`check_hyperparameters`]).
pub(crate) fn hyperparameters_ok(hp: &Hyperparameters, n_in: usize) -> bool {
    let nl = match hp.kind {
        KernelKind::SeArd => n_in,
        KernelKind::Se => 1,
    };
    let pos = |v: f64| v.is_finite() && v > 0.0;
    hp.n_in == n_in
        && hp.log_lengthscales.len() == nl
        && hp.log_signal.is_finite()
        && pos(hp.signal_variance())
        && hp.log_lengthscales.iter().all(|&l| {
            let e = l.exp();
            l.is_finite() && pos(e) && pos(1.0 / (e * e))
        })
        && hp.noise_floor.is_finite()
        && (0.0..=MAX_HYPERPARAMETER).contains(&hp.noise_floor)
        && hp.log_noise_excess.is_finite()
        && pos(hp.noise_variance())
}

/// Checks loaded hyperparameters: `n_in` inputs, the right number of lengthscales for
/// the kernel, and a finite positive kernel and noise.
pub(crate) fn check_hyperparameters(path: &str, hp: &Hyperparameters, n_in: usize) -> Result<()> {
    if hp.n_in != n_in {
        return Err(invalid_model(
            format!("{path}.n_in"),
            format!("is {}, expected {n_in}", hp.n_in),
        ));
    }
    let nl = match hp.kind {
        KernelKind::SeArd => n_in,
        KernelKind::Se => 1,
    };
    if hp.log_lengthscales.len() != nl {
        return Err(invalid_model(
            format!("{path}.log_lengthscales"),
            format!("has {} values, expected {nl}", hp.log_lengthscales.len()),
        ));
    }
    let pos = |v: f64| v.is_finite() && v > 0.0;
    if !pos(hp.signal_variance()) || !hp.log_signal.is_finite() {
        return Err(invalid_model(
            format!("{path}.log_signal"),
            format!("{} gives no finite positive signal variance", hp.log_signal),
        ));
    }
    for (i, &l) in hp.log_lengthscales.iter().enumerate() {
        let e = l.exp();
        if !(l.is_finite() && pos(e) && pos(1.0 / (e * e))) {
            return Err(invalid_model(
                format!("{path}.log_lengthscales[{i}]"),
                format!("{l} gives no finite positive lengthscale"),
            ));
        }
    }
    if !(hp.noise_floor.is_finite() && (0.0..=MAX_HYPERPARAMETER).contains(&hp.noise_floor)) {
        return Err(invalid_model(
            format!("{path}.noise_floor"),
            format!("{} is not in 0..=MAX_HYPERPARAMETER", hp.noise_floor),
        ));
    }
    if !(hp.log_noise_excess.is_finite() && pos(hp.noise_variance())) {
        return Err(invalid_model(
            format!("{path}.log_noise_excess"),
            format!(
                "{} gives no finite positive noise variance",
                hp.log_noise_excess
            ),
        ));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_stale_bound_is_rescanned_instead_of_refusing() {
        let hp = Hyperparameters::new(KernelKind::SeArd, 1, &[1.0], 1.0, 0.1, 0.0).unwrap();
        let settings = SogpSettings {
            capacity: 3,
            novelty: 1e-4,
            eta_scaling: true,
            rebuild_every: 0,
            jitter: 1e-8,
            window: 0,
        };
        let mut a = SparseOnlineGp::new(hp, settings);
        for i in 0..6 {
            a.update(&[i as f64 * 0.8], (i as f64).sin());
        }
        let mut b = a.clone();
        // Bounds at the limit, far above the true |C|, |Q| (as after very many
        // conservative increments): the next increment triggers an exact rescan.
        b.mag_c = MAX_STATE;
        b.mag_q = MAX_STATE;
        for i in 0..4 {
            let x = [i as f64 * 0.3 + 0.1];
            assert_eq!(a.update(&x, 1.0), b.update(&x, 1.0));
        }
        assert_eq!(a.alpha(), b.alpha());
        assert_eq!(a.c_matrix(), b.c_matrix());
        assert!(b.mag_c < 1e3 && b.mag_q < 1e6, "{} {}", b.mag_c, b.mag_q);
        // The tracked bounds are never below the true maxima.
        assert!(b.mag_c >= block_max_abs(&b.c, b.ld, b.n));
        assert!(b.mag_q >= block_max_abs(&b.q, b.ld, b.n));
    }
}
