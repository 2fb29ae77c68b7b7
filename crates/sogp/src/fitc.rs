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

use crate::cholesky;
use crate::error::{GpError, Result, all_finite, at_most, invalid_model, max_abs};
use crate::hyperlearn::LearnStatus;
use crate::kernel::{Hyperparameters, SeKernel};
use crate::limits::{MAX_CAPACITY, MAX_JITTER, MAX_MAGNITUDE, MAX_STATE, MAX_WINDOW};
use crate::linalg;
use crate::ncg::{Ncg, NcgOptions, NcgStatus};
use crate::online::{check_bounded, check_hyperparameters, hyperparameters_ok};
use crate::rng::SplitMix64;
use crate::scratch::Scratch;
use crate::sparse_evidence::{Gradients, SparseObjective, SparseWorkspace};
use crate::stats::{OptimiseReport, finite_or_max};
use crate::trust::{clamp_into, flatten};
use crate::window::Window;

/// The strong-Wolfe curvature fraction of the line searches of a batch optimisation
/// ([`FitcGp::optimise_on`]; Rasmussen's `minimize` uses 0.1).
pub const BATCH_CURVATURE: f64 = 0.1;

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
        cholesky::factor(&mut self.l, ld, m)
    }

    /// Adds one sample to `B_w` and `b_w` (rank-one Cholesky update); call
    /// [`Posterior::solve`] afterwards.
    fn absorb(&mut self, kernel: &SeKernel, sn2: f64, z: &[f64], x: &[f64], y: f64) {
        let gamma = self.whiten(kernel, sn2, z, x);
        self.absorb_whitened(gamma, y);
    }

    /// First half of [`Posterior::absorb`]: `v = L^{-1} k_M(x)` into `self.v`; returns
    /// `gamma_n`.
    fn whiten(&mut self, kernel: &SeKernel, sn2: f64, z: &[f64], x: &[f64]) -> f64 {
        let (m, ld) = (self.m, self.ld);
        let v = &mut self.v[..m];
        kernel.cross(z, m, x, v);
        cholesky::solve_lower(&self.l, ld, m, v);
        let qnn = linalg::dot(v, v);
        // (3.14) with k(x_n, x_n): lambda_n = k_nn - q_nn; gamma_n = lambda_n + sn^2.
        (kernel.diag() - qnn).max(0.0) + sn2
    }

    /// Second half of [`Posterior::absorb`], with `self.v` from [`Posterior::whiten`].
    fn absorb_whitened(&mut self, gamma: f64, y: f64) {
        let (m, ld) = (self.m, self.ld);
        let v = &mut self.v[..m];
        let c = y / gamma;
        for (b, vi) in self.bw[..m].iter_mut().zip(v.iter()) {
            *b += c * vi;
        }
        let s = 1.0 / gamma.sqrt();
        for vi in v.iter_mut() {
            *vi *= s;
        }
        cholesky::rank1_update(&mut self.lb, ld, m, v);
        self.samples += 1;
    }

    /// Whether the leading blocks of `L`, `L_B` (lower triangles), `b_w` and `w` are
    /// finite and at most [`MAX_STATE`] in magnitude, `O(M^2)`.
    fn is_sane(&self) -> bool {
        let (m, ld) = (self.m, self.ld);
        for j in 0..m {
            if !(max_abs(&self.l[j * ld + j..j * ld + m]) <= MAX_STATE
                && max_abs(&self.lb[j * ld + j..j * ld + m]) <= MAX_STATE)
            {
                return false;
            }
        }
        max_abs(&self.bw[..m]) <= MAX_STATE && max_abs(&self.w[..m]) <= MAX_STATE
    }

    /// `w = L^{-T} L_B^{-T} L_B^{-1} b_w`.
    fn solve(&mut self) {
        let (m, ld) = (self.m, self.ld);
        let w = &mut self.w[..m];
        w.copy_from_slice(&self.bw[..m]);
        cholesky::solve_lower(&self.lb, ld, m, w);
        cholesky::solve_lower_transpose(&self.lb, ld, m, w);
        cholesky::solve_lower_transpose(&self.l, ld, m, w);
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
    /// Trust region of online learning ([`crate::GpConfig::hyper_trust`]; `None`: the
    /// box `|theta| <= 15` only), its centre (the hyperparameters when online learning
    /// first started; set once `anchored`), and whether the running optimisation is an
    /// online one (batch fits, [`FitcGp::optimise_on`], ignore the region).
    #[serde(default)]
    trust: Option<f64>,
    #[serde(default)]
    anchor: Vec<f64>,
    #[serde(default)]
    anchored: bool,
    #[serde(default)]
    online: bool,
    /// The hyperparameters of the point under evaluation, clamped onto the box, and
    /// which of them were clamped.
    #[serde(skip)]
    point: Vec<f64>,
    #[serde(skip)]
    clamped: Vec<bool>,
    #[serde(skip)]
    sparse: Option<SparseWorkspace>,
    /// A FITC evaluation is under way in `sparse` at `eval_z` and `trial_hp` (not
    /// saved: a loaded model evaluates its pending point again).
    #[serde(skip)]
    pending: bool,
    /// The pseudo-inputs of the evaluation under way, and the gradient of the last one.
    #[serde(skip)]
    eval_z: Vec<f64>,
    #[serde(skip)]
    grad: Vec<f64>,
    #[serde(skip)]
    scratch: Scratch,
    /// What the last [`FitcGp::commit`] changed, to undo it.
    #[serde(skip)]
    undo: Undo,
    /// A swap in progress: the posterior of the candidate (`trial_hp`, pseudo-inputs in
    /// `params`) built from the buffer beside the one in use, a sample per unit
    /// ([`FitcGp::learn_step_with_budget`]); with its kernel, and the samples pushed
    /// into the buffer so far (to find the ones that came during the build).
    #[serde(skip)]
    shadow: Option<Shadow>,
    #[serde(skip)]
    shadow_post: Option<Posterior>,
    #[serde(skip)]
    shadow_kernel: Option<SeKernel>,
    #[serde(skip)]
    pushes: u64,
    /// The prepared update.
    #[serde(skip)]
    plan: AddPlan,
}

/// Where a resumable swap stands.
#[derive(Debug, Clone, Copy)]
enum Shadow {
    /// Factorise `K_M` of the candidate pseudo-inputs (`m` of them).
    Reset { m: usize },
    /// Absorb the buffered sample with push number `next` (0-based), or the oldest
    /// still buffered if it was overwritten; then those that came meanwhile.
    Absorb { next: u64 },
}

/// What [`FitcGp::prepare`] decided.
#[derive(Debug, Clone, Copy, Default)]
struct AddPlan {
    ready: bool,
    /// The sample becomes a pseudo-input (the posterior is rebuilt from the buffer).
    novel: bool,
    /// `gamma_n` of the rank-one update (`post.v` holds `v`).
    gamma: f64,
}

/// Preallocated copies of what an update changes, so that a committed update can be
/// undone bit for bit (when it turns out non-finite, or another output refuses).
#[derive(Debug, Clone, Default)]
struct Undo {
    active: bool,
    /// The whole posterior was saved (pseudo-input added), not only `L_B`, `b_w`, `w`.
    full: bool,
    m: usize,
    samples: u64,
    l: Vec<f64>,
    lb: Vec<f64>,
    bw: Vec<f64>,
    w: Vec<f64>,
    z_row: Vec<f64>,
    /// The window slot the push overwrote: `(y, id, head, len)`, and its input.
    slot: Option<(f64, u64, usize, usize)>,
    slot_x: Vec<f64>,
}

impl Undo {
    fn new(ld: usize, d: usize) -> Self {
        Self {
            l: vec![0.0; ld * ld],
            lb: vec![0.0; ld * ld],
            bw: vec![0.0; ld],
            w: vec![0.0; ld],
            z_row: vec![0.0; d],
            slot_x: vec![0.0; d],
            ..Self::default()
        }
    }

    fn fits(&self, ld: usize, d: usize) -> bool {
        self.l.len() == ld * ld && self.z_row.len() == d
    }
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
        let nh = hp.n_params();
        let np = nh + capacity * d;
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
            trust: None,
            anchor: vec![0.0; nh],
            anchored: false,
            online: false,
            point: vec![0.0; nh],
            clamped: vec![false; nh],
            sparse: Some(SparseWorkspace::new(window, capacity, d)),
            pending: false,
            eval_z: vec![0.0; capacity * d],
            grad: vec![0.0; np],
            scratch: Scratch::new(capacity),
            undo: Undo::new(capacity, d),
            plan: AddPlan::default(),
            shadow: None,
            shadow_post: Some(Posterior::new(capacity)),
            shadow_kernel: Some(SeKernel {
                signal_variance: 1.0,
                inv_sq_lengthscales: vec![1.0; d],
            }),
            pushes: 0,
        }
    }

    /// Sizes the buffers that are not serialised (after deserialisation).
    pub(crate) fn restore(&mut self) {
        self.post.v.resize(self.capacity, 0.0);
        self.scratch.ensure(self.capacity);
        if !self.undo.fits(self.capacity, self.hp.n_in) {
            self.undo = Undo::new(self.capacity, self.hp.n_in);
        }
        self.plan = AddPlan::default();
        self.pending = false;
        self.shadow = None;
        // Push numbers restart at a load: every buffered sample counts as pushed.
        self.pushes = self.pushes.max(self.data.len() as u64);
        if self
            .shadow_post
            .as_ref()
            .is_none_or(|p| p.ld != self.capacity)
        {
            self.shadow_post = Some(Posterior::new(self.capacity));
        }
        if self.shadow_kernel.is_none() {
            self.shadow_kernel = Some(self.hp.kernel());
        }
        self.eval_z.resize(self.capacity * self.hp.n_in, 0.0);
        self.grad.resize(self.params.len(), 0.0);
        let nh = self.hp.n_params();
        if self.anchor.len() != nh {
            self.anchor = vec![0.0; nh];
            self.anchored = false;
        }
        self.point.resize(nh, 0.0);
        self.clamped.resize(nh, false);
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

    /// The jitter on `K_M` (relative to `sf^2`).
    pub fn jitter(&self) -> f64 {
        self.jitter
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
        self.post.is_sane()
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
    /// is rebuilt from the buffer). A sample that would make the posterior non-finite or
    /// larger than [`MAX_STATE`] is refused: nothing changes and the result is `false`.
    pub fn add(&mut self, x: &[f64], y: f64) -> bool {
        self.prepare(x, y).is_ok() && self.commit(x, y).is_ok()
    }

    /// First half of an update: decides whether `x` becomes a pseudo-input, else
    /// computes the whitened `v` and checks (in `O(M)` beyond the solve) that the
    /// update of `b_w` stays finite and within [`MAX_STATE`]. Changes nothing but
    /// scratch. Returns the quantity that would overflow.
    pub(crate) fn prepare(&mut self, x: &[f64], y: f64) -> std::result::Result<(), &'static str> {
        self.plan = AddPlan::default();
        let m = self.post.m;
        let novel = m < self.capacity && self.is_novel(x);
        let mut gamma = 0.0;
        if !novel && m > 0 {
            gamma = self
                .post
                .whiten(&self.kernel, self.hp.noise_variance(), &self.z, x);
            let c = y / gamma;
            let s = 1.0 / gamma.sqrt();
            let v = &self.post.v[..m];
            if !(gamma > 0.0 && c.is_finite() && s.is_finite() && all_finite(v)) {
                return Err("lb");
            }
            for (b, vi) in self.post.bw[..m].iter().zip(v) {
                if !at_most((b + c * vi).abs(), MAX_STATE) {
                    return Err("bw");
                }
            }
        }
        self.plan = AddPlan {
            ready: true,
            novel,
            gamma,
        };
        Ok(())
    }

    /// Second half of an update: applies what [`FitcGp::prepare`] planned, saving what
    /// it changes first; if the posterior comes out non-finite or above [`MAX_STATE`],
    /// undoes it (bit for bit) and returns the quantity.
    pub(crate) fn commit(&mut self, x: &[f64], y: f64) -> std::result::Result<(), &'static str> {
        let plan = self.plan;
        debug_assert!(plan.ready, "commit without prepare");
        self.plan.ready = false;
        let m = self.post.m;
        let (ld, d) = (self.capacity, self.hp.n_in);
        // Save the window slot the push overwrites.
        let u = &mut self.undo;
        u.slot = self.data.next_slot().map(|(sx, sy, id, head, len)| {
            u.slot_x.copy_from_slice(sx);
            (sy, id, head, len)
        });
        u.active = true;
        u.full = plan.novel;
        u.m = m;
        u.samples = self.post.samples;
        if plan.novel {
            // The rebuild rewrites the leading (m + 1) blocks of L and L_B, b_w and w.
            let mm = m + 1;
            for j in 0..mm {
                let r = j * ld..j * ld + mm;
                u.l[r.clone()].copy_from_slice(&self.post.l[r.clone()]);
                u.lb[r.clone()].copy_from_slice(&self.post.lb[r]);
            }
            u.bw[..mm].copy_from_slice(&self.post.bw[..mm]);
            u.w[..mm].copy_from_slice(&self.post.w[..mm]);
            u.z_row.copy_from_slice(&self.z[m * d..(m + 1) * d]);
        } else if m > 0 {
            // The rank-one update changes the lower triangle of L_B, b_w and w.
            for j in 0..m {
                let r = j * ld + j..j * ld + m;
                u.lb[r.clone()].copy_from_slice(&self.post.lb[r]);
            }
            u.bw[..m].copy_from_slice(&self.post.bw[..m]);
            u.w[..m].copy_from_slice(&self.post.w[..m]);
        }
        if u.slot.is_some() {
            self.pushes += 1;
        }
        self.data.push(x, y, self.post.samples + 1);
        if plan.novel {
            self.z[m * d..(m + 1) * d].copy_from_slice(x);
            self.post.m = m + 1;
            if !self.rebuild_from_buffer() {
                self.post.m = m;
                if !self.rebuild_from_buffer() {
                    self.rollback();
                    return Err("w");
                }
            }
            return Ok(());
        }
        if m == 0 {
            return Ok(());
        }
        self.post.absorb_whitened(plan.gamma, y);
        self.post.solve();
        if !self.post.is_sane() {
            self.rollback();
            return Err("w");
        }
        Ok(())
    }

    /// Undoes the last [`FitcGp::commit`] (once), bit for bit.
    pub(crate) fn rollback(&mut self) {
        let u = &mut self.undo;
        if !u.active {
            return;
        }
        u.active = false;
        let (ld, d, m) = (self.capacity, self.hp.n_in, u.m);
        if let Some((y, id, head, len)) = u.slot {
            self.data.undo_push(&u.slot_x, y, id, head, len);
            self.pushes = self.pushes.saturating_sub(1);
        }
        if u.full {
            let mm = m + 1;
            for j in 0..mm {
                let r = j * ld..j * ld + mm;
                self.post.l[r.clone()].copy_from_slice(&u.l[r.clone()]);
                self.post.lb[r.clone()].copy_from_slice(&u.lb[r]);
            }
            self.post.bw[..mm].copy_from_slice(&u.bw[..mm]);
            self.post.w[..mm].copy_from_slice(&u.w[..mm]);
            self.z[m * d..(m + 1) * d].copy_from_slice(&u.z_row);
        } else if m > 0 {
            for j in 0..m {
                let r = j * ld + j..j * ld + m;
                self.post.lb[r.clone()].copy_from_slice(&u.lb[r]);
            }
            self.post.bw[..m].copy_from_slice(&u.bw[..m]);
            self.post.w[..m].copy_from_slice(&u.w[..m]);
        }
        self.post.m = m;
        self.post.samples = u.samples;
    }

    /// Whether `x` is far enough from the pseudo-inputs to become one.
    fn is_novel(&mut self, x: &[f64]) -> bool {
        let (m, ld) = (self.post.m, self.capacity);
        let v = &mut self.post.v[..m];
        self.kernel.cross(&self.z, m, x, v);
        cholesky::solve_lower(&self.post.l, ld, m, v);
        let gamma = self.kernel.diag() * (1.0 + self.jitter) - linalg::dot(v, v);
        gamma > 1e-4 * self.kernel.diag()
    }

    /// Replaces the posterior by the one of `n` row-major samples (normalised inputs,
    /// targets minus prior), `O(N M^2)`; the last `window` of them fill the buffer.
    /// Returns `false` if `K_M` is singular or the posterior is not finite (or above
    /// [`MAX_STATE`]).
    pub fn fit_posterior(&mut self, x: &[f64], y: &[f64], n: usize) -> bool {
        self.fit_posterior_checked(x, y, n).is_ok()
    }

    /// [`FitcGp::fit_posterior`] with the reason of a failure: `K_M` singular, or the
    /// posterior not finite (output 0).
    pub(crate) fn fit_posterior_checked(&mut self, x: &[f64], y: &[f64], n: usize) -> Result<()> {
        let d = self.hp.n_in;
        if !self
            .post
            .reset(&self.kernel, self.jitter, &self.z, self.post.m)
        {
            return Err(GpError::NotPositiveDefinite("K_M"));
        }
        self.data.clear();
        let sn2 = self.hp.noise_variance();
        for t in 0..n {
            let xt = &x[t * d..(t + 1) * d];
            self.post.absorb(&self.kernel, sn2, &self.z, xt, y[t]);
            self.data.push(xt, y[t], t as u64 + 1);
        }
        self.post.solve();
        if !self.post.is_sane() {
            return Err(GpError::NonFiniteUpdate {
                output: 0,
                field: "w",
            });
        }
        Ok(())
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
            cholesky::solve_lower(&self.post.l, ld, m, k);
            let a = linalg::dot(k, k);
            cholesky::solve_lower(&self.post.lb, ld, m, k);
            let b = linalg::dot(k, k);
            (mu, (self.kernel.diag() - a + b).max(0.0))
        })
    }

    /// Negative FITC log likelihood of the buffered samples under the current model.
    pub fn buffer_nlml(&mut self) -> Option<f64> {
        // Uses the optimisation's workspace: an evaluation under way starts again.
        self.pending = false;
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

    /// Confines online learning to a trust region of half-width `trust` about the
    /// hyperparameters it starts from ([`crate::GpConfig::hyper_trust`]; `None`: off).
    pub fn with_trust(mut self, trust: Option<f64>) -> Self {
        self.trust = trust;
        self
    }

    /// The trust region's half-width, if one is set.
    pub fn trust(&self) -> Option<f64> {
        self.trust
    }

    /// Where the trust region is centred (the log-hyperparameters when online learning
    /// first started), once it has.
    pub fn anchor(&self) -> Option<&[f64]> {
        self.anchored.then_some(&self.anchor[..])
    }

    /// The trust region in force for the running optimisation (online ones only).
    fn region(&self) -> Option<f64> {
        if self.online { self.trust } else { None }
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
        self.online = x.is_none();
        if self.online && !self.anchored {
            // The trust region is centred where online learning starts.
            self.anchor.copy_from_slice(&self.params[..np]);
            self.anchored = true;
        }
        self.params[np..].copy_from_slice(&self.z);
        self.ncg.reset(&self.params);
        self.running = true;
        true
    }

    /// Advances NCG by at most `budget` floating-point operations of FITC evaluation
    /// (at least one work unit): asks for a point and starts its evaluation if none is
    /// under way, and tells NCG the result when the evaluation is done (`None` until
    /// then).
    fn advance(&mut self, budget: u64) -> Option<NcgStatus> {
        let d = self.hp.n_in;
        let (m, n) = (self.post.m, self.n_snap);
        let np = self.hp.n_params();
        if self.sparse.is_none() {
            self.sparse = Some(SparseWorkspace::new(self.data.capacity(), self.capacity, d));
        }
        if !self.pending {
            let trust = self.region();
            let Some(p) = self.ncg.ask() else {
                return Some(self.ncg.status());
            };
            // The objective is evaluated at the log-hyperparameters clamped to the box
            // `|theta| <= MAX_LOG` (and, online, the trust region; `crate::trust`;
            // their gradient is zero outside it, below). Refusing
            // points outside instead made NCG fail: the noise's log-excess `t_n` runs
            // into `-MAX_LOG` when the noise reaches its floor (the likelihood still
            // falls, negligibly, as `t_n -> -inf`), and every step along a direction
            // that keeps pushing it was refused until the back-off gave up (on 21-input
            // arm data after 6 to 90 of 500 iterations, at nMSE 1.2 to 85 times GPy's).
            let ok = all_finite(p);
            if ok {
                clamp_into(
                    &p[..np],
                    &self.anchor,
                    trust,
                    &mut self.point,
                    &mut self.clamped,
                );
                self.trial_hp.set_params(&self.point);
                self.eval_z.copy_from_slice(&p[np..]);
            }
            let sparse = self.sparse.as_mut().expect("workspace");
            if !ok
                || sparse
                    .begin(
                        SparseObjective::Fitc,
                        &self.trial_hp,
                        m,
                        n,
                        self.jitter,
                        Gradients::ALL,
                    )
                    .is_err()
            {
                self.grad.fill(0.0);
                return Some(self.ncg.tell(f64::NAN, &self.grad));
            }
            self.pending = true;
        }
        let sparse = self.sparse.as_mut().expect("workspace");
        let r = sparse.resume(&self.eval_z, &self.snap_x, &self.snap_y, budget)?;
        self.pending = false;
        self.grad.fill(0.0);
        self.grad[..np].copy_from_slice(sparse.grad_theta());
        // f(clamp(theta)) is flat in a coordinate outside the box.
        flatten(&mut self.grad[..np], &self.clamped);
        // The pseudo-inputs the evaluation began with (more may have been added since).
        let gz = sparse.grad_z();
        self.grad[np..np + gz.len()].copy_from_slice(gz);
        Some(self.ncg.tell(r.unwrap_or(f64::NAN), &self.grad))
    }

    /// Ends the optimisation: swaps its best point in if the likelihood improved.
    fn finish(&mut self, status: NcgStatus) -> LearnStatus {
        self.running = false;
        self.runs += 1;
        self.last = Some(OptimiseReport {
            initial_nlml: finite_or_max(self.ncg.initial_value()),
            final_nlml: finite_or_max(self.ncg.best_value()),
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
        self.params.copy_from_slice(self.ncg.best());
        // The value at the best point is that of its clamped hyperparameters.
        let trust = self.region();
        clamp_into(
            &self.params[..np],
            &self.anchor,
            trust,
            &mut self.point,
            &mut self.clamped,
        );
        self.params[..np].copy_from_slice(&self.point);
        // The candidate: hyperparameters in `trial_hp`, pseudo-inputs in
        // `params[np..]`; its posterior is built from the buffer beside the one in use.
        self.trial_hp.assign(&self.hp);
        self.trial_hp.set_params(&self.params[..np]);
        if !(hyperparameters_ok(&self.trial_hp, self.hp.n_in) && all_finite(&self.params)) {
            // Never swap in non-finite hyperparameters or pseudo-inputs.
            return LearnStatus::Kept;
        }
        self.shadow = Some(Shadow::Reset { m: self.post.m });
        LearnStatus::Running
    }

    /// Advances a swap in progress by about `budget` flops (at least one unit):
    /// `Swapped` when the candidate's posterior is complete and replaces the one in
    /// use (with its hyperparameters and pseudo-inputs), `Kept` if it cannot be built
    /// (singular `K_M`, or not finite), `Running` until then. The result is the
    /// posterior [`FitcGp::rebuild_from_buffer`] would give from the samples buffered
    /// when the last unit runs (bit for bit, if none came meanwhile). Allocation-free.
    fn advance_swap(&mut self, budget: u64) -> LearnStatus {
        let (Some(post), Some(kernel)) = (self.shadow_post.as_mut(), self.shadow_kernel.as_mut())
        else {
            self.shadow = None;
            return LearnStatus::Kept;
        };
        let (np, d) = (self.hp.n_params(), self.hp.n_in);
        let sn2 = self.trial_hp.noise_variance();
        let mut spent = 0u64;
        loop {
            let Some(stage) = self.shadow else {
                return LearnStatus::Kept;
            };
            let m = match stage {
                Shadow::Reset { m } => m,
                Shadow::Absorb { .. } => post.m,
            } as u64;
            let cost = match stage {
                Shadow::Reset { .. } => m * m * m / 3 + 3 * m * m * d as u64,
                Shadow::Absorb { .. } => 3 * m * d as u64 + 3 * m * m,
            };
            if spent > 0 && spent.saturating_add(cost) > budget {
                return LearnStatus::Running;
            }
            spent = spent.saturating_add(cost);
            let z = &self.params[np..];
            match stage {
                Shadow::Reset { m } => {
                    kernel.set_from(&self.trial_hp);
                    if !post.reset(kernel, self.jitter, z, m) {
                        self.shadow = None;
                        return LearnStatus::Kept;
                    }
                    let oldest = self.pushes.saturating_sub(self.data.len() as u64);
                    self.shadow = Some(Shadow::Absorb { next: oldest });
                }
                Shadow::Absorb { next } => {
                    let oldest = self.pushes.saturating_sub(self.data.len() as u64);
                    let next = next.max(oldest);
                    if next < self.pushes {
                        let (x, y, _) = self.data.get((next - oldest) as usize);
                        post.absorb(kernel, sn2, z, x, y);
                        self.shadow = Some(Shadow::Absorb { next: next + 1 });
                        continue;
                    }
                    // Every buffered sample is in: solve, check, and swap.
                    self.shadow = None;
                    post.solve();
                    if !post.is_sane() {
                        return LearnStatus::Kept;
                    }
                    std::mem::swap(&mut self.post, post);
                    self.hp.assign(&self.trial_hp);
                    self.kernel.set_from(&self.hp);
                    // Z takes the candidate (params[np..] receives the old Z).
                    for (a, b) in self.z.iter_mut().zip(&mut self.params[np..]) {
                        std::mem::swap(a, b);
                    }
                    self.swaps += 1;
                    return LearnStatus::Swapped;
                }
            }
        }
    }

    /// Ends the running optimisation now and swaps its best point in if it improved the
    /// likelihood (the explicit call; otherwise new values wait for the end of the run).
    pub fn apply_now(&mut self) -> LearnStatus {
        if self.shadow.is_none() {
            if !self.running {
                return LearnStatus::Kept;
            }
            self.pending = false;
            let status = self.ncg.status();
            let s = self.finish(status);
            if s != LearnStatus::Running {
                return s;
            }
        }
        self.advance_swap(u64::MAX)
    }

    /// One step of incremental re-optimisation on the buffered samples with an
    /// unlimited budget: starts an optimisation of `Z` and the hyperparameters if none
    /// is running, else advances it by one whole FITC evaluation
    /// (`O(W M^2 + W M D)`); when it finishes with a better likelihood, swaps the result
    /// in and rebuilds the posterior from the buffer. Allocation-free.
    pub fn learn_step(&mut self) -> LearnStatus {
        self.learn_step_with_budget(u64::MAX)
    }

    /// As [`FitcGp::learn_step`], but with about `budget` floating-point operations of
    /// evaluation at most (at least one work unit, see
    /// `SparseWorkspace::resume`); an evaluation that
    /// does not fit continues in the next step.
    pub fn learn_step_with_budget(&mut self, budget: u64) -> LearnStatus {
        if self.shadow.is_some() {
            return self.advance_swap(budget);
        }
        if !self.running && !self.start_run(None) {
            return LearnStatus::NotEnoughData;
        }
        match self.advance(budget) {
            None | Some(NcgStatus::Running) => LearnStatus::Running,
            Some(s) => match self.finish(s) {
                // The swap's first units run in this step if the budget allows (all of
                // them with an unlimited budget).
                LearnStatus::Running if budget == u64::MAX => self.advance_swap(budget),
                other => other,
            },
        }
    }

    /// Checks a loaded SPGP output: shapes consistent with `n_in`, the capacity and the
    /// buffer, counts within them, every number finite and within its bound,
    /// hyperparameters positive, `L` the Cholesky factor of `K_M` of the pseudo-inputs
    /// (recomputed), `L_B` a factor of a matrix `>= I`, `w` the solution from `b_w`.
    /// `path` names it in errors.
    pub(crate) fn validate(&self, path: &str, n_in: usize) -> Result<()> {
        let f = |field: &str| format!("{path}.{field}");
        check_hyperparameters(&f("hp"), &self.hp, n_in)?;
        if self.kernel != self.hp.kernel() {
            return Err(invalid_model(
                f("kernel"),
                "does not match the hyperparameters `hp`",
            ));
        }
        check_hyperparameters(&f("trial_hp"), &self.trial_hp, n_in)?;
        crate::trust::check_loaded(path, self.trust, &self.anchor, self.hp.n_params())?;
        if self.trial_hp.kind != self.hp.kind {
            return Err(invalid_model(
                f("trial_hp.kind"),
                "differs from the model's kernel",
            ));
        }
        let (cap, d) = (self.capacity, n_in);
        if cap == 0 || cap > MAX_CAPACITY {
            return Err(invalid_model(
                f("capacity"),
                format!("{cap} is not in 1..=MAX_CAPACITY"),
            ));
        }
        if !(self.jitter.is_finite() && (0.0..=MAX_JITTER).contains(&self.jitter)) {
            return Err(invalid_model(
                f("jitter"),
                format!("{} is not in 0..=MAX_JITTER", self.jitter),
            ));
        }
        let w = self.data.capacity();
        if w > MAX_WINDOW {
            return Err(invalid_model(
                f("data.capacity"),
                format!("{w} is above MAX_WINDOW"),
            ));
        }
        self.data.validate(&f("data"), d, w, MAX_MAGNITUDE)?;
        let p = &self.post;
        if p.ld != cap || p.m > cap {
            return Err(invalid_model(
                f("post"),
                format!(
                    "ld = {} and m = {} do not fit the capacity {cap}",
                    p.ld, p.m
                ),
            ));
        }
        let np = self.hp.n_params() + cap * d;
        for (field, got, expected) in [
            ("z", self.z.len(), cap * d),
            ("post.l", p.l.len(), cap * cap),
            ("post.lb", p.lb.len(), cap * cap),
            ("post.bw", p.bw.len(), cap),
            ("post.w", p.w.len(), cap),
            ("params", self.params.len(), np),
            ("snap_x", self.snap_x.len(), w * d),
            ("snap_y", self.snap_y.len(), w),
        ] {
            if got != expected {
                return Err(invalid_model(
                    f(field),
                    format!("has {got} values, expected {expected}"),
                ));
            }
        }
        if self.n_snap > w {
            return Err(invalid_model(
                f("n_snap"),
                format!("{} exceeds the buffer of {w}", self.n_snap),
            ));
        }
        for (field, v, limit) in [
            ("z", &self.z, f64::MAX),
            ("post.l", &p.l, MAX_STATE),
            ("post.lb", &p.lb, MAX_STATE),
            ("post.bw", &p.bw, MAX_STATE),
            ("post.w", &p.w, MAX_STATE),
            ("params", &self.params, f64::MAX),
            ("snap_x", &self.snap_x, f64::MAX),
            ("snap_y", &self.snap_y, f64::MAX),
        ] {
            check_bounded(&f(field), v, limit)?;
        }
        self.ncg.validate(&f("ncg"), np)?;
        crate::limits::check_counts(
            path,
            &[
                ("post.samples", p.samples),
                ("runs", self.runs),
                ("swaps", self.swaps),
            ],
        )?;
        let (m, ld) = (p.m, cap);
        if m > 0 {
            // L must be the factor of K_M + jitter sf^2 I of the pseudo-inputs in use.
            let mut fresh = Posterior::new(ld);
            if !fresh.reset(&self.kernel, self.jitter, &self.z, m) {
                return Err(invalid_model(
                    f("z"),
                    "K_M of the pseudo-inputs is not positive definite",
                ));
            }
            let scale = (self.kernel.diag() * (1.0 + self.jitter)).sqrt();
            for j in 0..m {
                for i in j..m {
                    let (a, b) = (p.l[i + j * ld], fresh.l[i + j * ld]);
                    if !at_most((a - b).abs(), 1e-8 * scale) {
                        return Err(invalid_model(
                            format!("{path}.post.l[{}]", i + j * ld),
                            format!("{a} is not the Cholesky factor of K_M ({b})"),
                        ));
                    }
                }
                // B_w = I + sum v v^T / gamma >= I: the diagonal of its factor is >= 1.
                let lbjj = p.lb[j + j * ld];
                if !at_most(1.0 - 1e-12, lbjj) {
                    return Err(invalid_model(
                        format!("{path}.post.lb[{}]", j + j * ld),
                        format!("diagonal {lbjj} of the factor of B_w is below 1"),
                    ));
                }
            }
            // w = L^-T L_B^-T L_B^-1 b_w.
            fresh.lb.copy_from_slice(&p.lb);
            fresh.bw.copy_from_slice(&p.bw);
            fresh.l.copy_from_slice(&p.l);
            fresh.m = m;
            fresh.solve();
            let wmax = max_abs(&fresh.w[..m]);
            for i in 0..m {
                if !at_most((p.w[i] - fresh.w[i]).abs(), 1e-9 * wmax) {
                    return Err(invalid_model(
                        format!("{path}.post.w[{i}]"),
                        format!("{} does not follow from b_w ({})", p.w[i], fresh.w[i]),
                    ));
                }
            }
        }
        Ok(())
    }

    /// Runs a whole optimisation on `n` row-major samples (at most the window size;
    /// typically a subset of a batch), swapping the result in if it improved the
    /// likelihood. The posterior is rebuilt from the buffer; call
    /// [`FitcGp::fit_posterior`] afterwards to condition on the whole batch.
    ///
    /// The line search is the inexact one (`NcgOptions::curvature` =
    /// `BATCH_CURVATURE`) unless the options ask for one: with hundreds of parameters
    /// (`M D` pseudo-input coordinates) the iterations, not the exactness of each line
    /// search, decide how close a run gets to an optimum.
    pub fn optimise_on(&mut self, x: &[f64], y: &[f64], n: usize) -> Option<OptimiseReport> {
        let options = self.ncg.options().clone();
        self.optimise_on_with(x, y, n, &options)
    }

    /// [`FitcGp::optimise_on`] with other optimiser settings for this one optimisation
    /// (`Spgp::fit`'s [`GpConfig::fit_ncg_options`](crate::GpConfig::fit_ncg_options));
    /// the model's own settings, used by [`FitcGp::learn_step`], are kept.
    pub fn optimise_on_with(
        &mut self,
        x: &[f64],
        y: &[f64],
        n: usize,
        options: &NcgOptions,
    ) -> Option<OptimiseReport> {
        let saved = self.ncg.options().clone();
        let mut run = options.clone();
        if run.curvature == 0.0 {
            run.curvature = BATCH_CURVATURE;
        }
        self.ncg.set_options(run);
        if !self.start_run(Some((x, y, n))) {
            self.ncg.set_options(saved);
            return None;
        }
        loop {
            if let Some(s) = self.advance(u64::MAX)
                && s != NcgStatus::Running
            {
                self.ncg.set_options(saved);
                if self.finish(s) == LearnStatus::Running {
                    self.advance_swap(u64::MAX);
                }
                return self.last.clone();
            }
        }
    }
}

#[cfg(test)]
impl FitcGp {
    /// Puts a NaN into the factor `L_B` (which an update's checks before the commit do
    /// not read), for the tests of the rollback.
    pub(crate) fn poison_lb(&mut self) {
        self.post.lb[1] = f64::NAN;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::kernel::KernelKind;

    fn gp() -> FitcGp {
        let hp = Hyperparameters::new(KernelKind::SeArd, 2, &[0.8], 1.0, 0.05, 1e-6).unwrap();
        FitcGp::new(hp, 4, 6, 1e-6, NcgOptions::default())
    }

    fn state(gp: &FitcGp) -> String {
        serde_json::to_string(gp).unwrap()
    }

    #[test]
    fn a_failed_rank_one_update_is_rolled_back_bit_for_bit() {
        let mut g = gp();
        for i in 0..12 {
            let x = [(i as f64 * 0.7).sin() * 2.0, (i as f64 * 1.3).cos() * 2.0];
            assert!(g.add(&x, x[0].sin()));
        }
        assert_eq!(g.post.m, 4);
        g.poison_lb();
        let before = state(&g);
        // The checks before the commit pass; L_B's NaN makes w NaN: undone.
        assert!(g.prepare(&[0.3, 0.1], 0.5).is_ok());
        assert_eq!(g.commit(&[0.3, 0.1], 0.5), Err("w"));
        assert_eq!(state(&g), before);
        assert!(!g.add(&[0.3, 0.1], 0.5));
        assert_eq!(state(&g), before);
    }

    #[test]
    fn a_failed_pseudo_input_addition_is_rolled_back_bit_for_bit() {
        let mut g = gp();
        assert!(g.add(&[0.0, 0.0], 1.0));
        assert!(g.add(&[1.5, 0.0], 0.5));
        assert_eq!(g.post.m, 2);
        // A NaN in the buffer makes every rebuild from it fail: the new pseudo-input,
        // the window push and the posterior are all undone.
        g.data.push(&[0.5, 0.5], f64::NAN, 99);
        let before = state(&g);
        assert!(!g.add(&[-1.5, 1.0], 0.2));
        assert_eq!(state(&g), before);
    }
}
