//! Swapping new hyperparameters into a SOGP: the posterior is rebuilt from the basis
//! vectors and the window of recent samples under the new kernel.
//!
//! `alpha` and `C` are only meaningful for the kernel they were computed with, so after
//! a hyperparameter change the posterior is recomputed as the projected-process
//! posterior on the BV set `B` from the data `D` (BVs with their observed targets plus
//! the window): with `K_B = L_B L_B^T`, `v_t = L_B^{-1} k_B(x_t)` and
//! `B_w = I + sn^-2 sum_t v_t v_t^T`, `b = sn^-2 sum_t v_t y_t`,
//!
//! - `alpha = L_B^{-T} B_w^{-1} b` (`= (sn^2 K_B + K_BD K_DB)^{-1} K_BD y`),
//! - `C = L_B^{-T} (B_w^{-1} - I) L_B^{-1}` (`= A^{-1} - K_B^{-1}`, `A = K_B + sn^-2 K_BD K_DB`),
//! - `Q = K_B^{-1}`.
//!
//! With `D = B` this is the exact GP on the BVs (`alpha = K_y^{-1} y`, `C = -K_y^{-1}`).
//! Before that, BVs that the new kernel makes redundant (novelty below the threshold
//! given the BVs kept before them) are dropped from the BV set (their samples stay in
//! `D`). `O(M^2 |D| + M^3)`, allocation-free with a [`RebuildWork`].
//!
//! A swap can also run as resumable work units ([`SparseOnlineGp::swap_resume`], as the
//! hyperparameter learner runs it inside a control loop): a snapshot of the BVs and
//! window is taken first; then the selection of one BV, `Q`, one data point, the
//! factorisation of `B_w` with `alpha`, its inverse, and each half of `C` are units;
//! the result replaces the posterior, and the samples the model learned meanwhile are
//! then learned again, one per unit, on the new posterior (in their order), so that
//! the outcome is the rebuild at the snapshot followed by online updates with the
//! later samples. The model predicts and learns as usual while the work is pending.

use crate::cholesky;
use crate::error::{all_finite, max_abs};
use crate::kernel::{Hyperparameters, SeKernel};
use crate::limits::MAX_STATE;
use crate::linalg;
use crate::online::{SparseOnlineGp, block_max_abs, hyperparameters_ok, novelty_threshold};

/// Scratch memory for rebuilding a SOGP with capacity `M` (`ld = M + 1`) and a window
/// of `W` samples; every SOGP owns one, so rebuilds do not allocate.
#[derive(Debug, Clone, Default)]
pub struct RebuildWork {
    ld: usize,
    data_x: Vec<f64>,
    data_y: Vec<f64>,
    kernel: SeKernel,
    lb: Vec<f64>,
    lw: Vec<f64>,
    g: Vec<f64>,
    ct: Vec<f64>,
    pub(crate) qt: Vec<f64>,
    v: Vec<f64>,
    b: Vec<f64>,
    sel: Vec<usize>,
    /// Resumable swap: `Q` of the selected BVs, the snapshot's BV ids, one replayed
    /// input, and where the job stands.
    job_q: Vec<f64>,
    ids: Vec<u64>,
    xr: Vec<f64>,
    job: Job,
    snapshot: Snapshot,
    /// What the job is for, and (recovery) the hyperparameters it rebuilds with.
    kind: JobKind,
    hp: Option<Hyperparameters>,
}

/// What a resumable rebuild is for.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
enum JobKind {
    /// New hyperparameters ([`SparseOnlineGp::swap_resume`]).
    #[default]
    Swap,
    /// The posterior broke down (round-off); rebuilt with the hyperparameters in use,
    /// in slices run by the updates.
    Recovery,
}

/// Where a resumable swap stands ([`SparseOnlineGp::swap_resume`]).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
enum Job {
    /// No swap in progress.
    #[default]
    Idle,
    /// To start: the snapshot is the next unit.
    Begin,
    /// Selecting the BVs: the next candidate (of the snapshot's first `n_bv` rows).
    Select { next: usize, m: usize },
    /// `Q = K_B^{-1}`.
    Inverse { m: usize },
    /// Accumulating `B_w` and `b`: the next data point.
    Data { next: usize, m: usize },
    /// Factor `B_w`, solve for `alpha`.
    Factor { m: usize },
    /// `B_w^{-1}`, then `G = L_B^{-T} (B_w^{-1} - I)`.
    Correct { m: usize },
    /// `C = L_B^{-T} G^T`, bounds, and the new posterior replaces the old.
    Commit { m: usize },
    /// Learning again the samples with ids in `next..=end`.
    Replay { next: u64, end: u64 },
    /// The new posterior is in use and a full rebuild has since learned the samples
    /// that were to be replayed.
    Done,
}

/// The snapshot a resumable swap works on: sizes and the last sample id it includes.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
struct Snapshot {
    n_data: usize,
    n_bv: usize,
    last_id: u64,
}

impl RebuildWork {
    /// Scratch for a SOGP with leading dimension `ld = M + 1`, a window of `window`
    /// samples and input dimension `n_in`.
    pub fn new(ld: usize, window: usize, n_in: usize) -> Self {
        Self {
            ld,
            data_x: vec![0.0; (ld + window) * n_in],
            data_y: vec![0.0; ld + window],
            kernel: SeKernel {
                signal_variance: 1.0,
                inv_sq_lengthscales: vec![1.0; n_in],
            },
            lb: vec![0.0; ld * ld],
            lw: vec![0.0; ld * ld],
            g: vec![0.0; ld * ld],
            ct: vec![0.0; ld * ld],
            qt: vec![0.0; ld * ld],
            v: vec![0.0; ld],
            b: vec![0.0; ld],
            sel: vec![0; ld],
            job_q: vec![0.0; ld * ld],
            ids: vec![0; ld],
            xr: vec![0.0; n_in],
            job: Job::Idle,
            snapshot: Snapshot::default(),
            kind: JobKind::Swap,
            hp: Some(Hyperparameters {
                kind: crate::kernel::KernelKind::SeArd,
                n_in,
                log_signal: 0.0,
                log_lengthscales: vec![0.0; n_in],
                log_noise_excess: 0.0,
                noise_floor: 0.0,
            }),
        }
    }

    /// Whether a recovery of a broken posterior is in progress and the posterior not
    /// yet replaced (samples wait in the window meanwhile).
    pub(crate) fn recovering(&self) -> bool {
        self.kind == JobKind::Recovery
            && !matches!(self.job, Job::Idle | Job::Replay { .. } | Job::Done)
    }

    /// Whether samples learned during a rebuild are still to be learned again.
    pub(crate) fn replay_pending(&self) -> bool {
        matches!(self.job, Job::Replay { .. })
    }

    /// Starts a recovery with the hyperparameters in use `hp` (ending any swap in
    /// progress: it starts again afterwards). Allocation-free.
    pub(crate) fn start_recovery(&mut self, hp: &Hyperparameters) {
        match &mut self.hp {
            Some(own) => own.assign(hp),
            None => self.hp = Some(hp.clone()),
        }
        self.kind = JobKind::Recovery;
        self.job = Job::Begin;
    }

    /// After `B_w = L_W L_W^T` is factorised: `alpha = L_B^{-T} B_w^{-1} b` into `b`.
    fn solve_alpha(&mut self, m: usize) {
        let ld = self.ld;
        cholesky::solve_lower(&self.lw, ld, m, &mut self.b[..m]);
        cholesky::solve_lower_transpose(&self.lw, ld, m, &mut self.b[..m]);
        cholesky::solve_lower_transpose(&self.lb, ld, m, &mut self.b[..m]);
    }

    /// First half of `C = L_B^{-T} (B_w^{-1} - I) L_B^{-1}`: `G = L_B^{-T} (B_w^{-1} - I)`.
    fn correction_g(&mut self, m: usize) {
        let ld = self.ld;
        cholesky::inverse(&self.lw, ld, m, &mut self.g, ld);
        for j in 0..m {
            self.g[j + j * ld] -= 1.0;
            cholesky::solve_lower_transpose(&self.lb, ld, m, &mut self.g[j * ld..j * ld + m]);
        }
    }

    /// Second half: `C = L_B^{-T} G^T` into `ct` (symmetrised); returns `max |C_ij|`.
    fn correction_c(&mut self, m: usize) -> f64 {
        let ld = self.ld;
        for j in 0..m {
            for i in 0..m {
                self.ct[i + j * ld] = self.g[j + i * ld];
            }
        }
        for j in 0..m {
            cholesky::solve_lower_transpose(&self.lb, ld, m, &mut self.ct[j * ld..j * ld + m]);
        }
        linalg::symmetrise(&mut self.ct, ld, m);
        block_max_abs(&self.ct, ld, m)
    }

    /// Whether this work fits a SOGP with leading dimension `ld`, window `window`.
    pub(crate) fn fits(&self, ld: usize, window: usize) -> bool {
        self.ld == ld && self.data_y.len() == ld + window
    }
}

/// Copies the BVs and the window samples that are not BVs (by sample id) into `x`, `y`;
/// returns how many. The BVs come first.
pub(crate) fn collect_data(gp: &SparseOnlineGp, x: &mut [f64], y: &mut [f64]) -> usize {
    let d = gp.hp.n_in;
    let mut n = 0;
    for i in 0..gp.n {
        x[n * d..(n + 1) * d].copy_from_slice(&gp.bv[i * d..(i + 1) * d]);
        y[n] = gp.bv_target[i];
        n += 1;
    }
    let w = gp.window();
    for t in 0..w.len() {
        let (xt, yt, id) = w.get(t);
        if gp.bv_id[..gp.n].contains(&id) {
            continue;
        }
        x[n * d..(n + 1) * d].copy_from_slice(xt);
        y[n] = yt;
        n += 1;
    }
    n
}

impl SparseOnlineGp {
    /// Replaces the hyperparameters by `hp` and rebuilds the posterior from the current
    /// BVs and window. Returns `false`, leaving the model unchanged, if a factorisation
    /// fails. Allocation-free.
    pub fn swap_hyperparameters(&mut self, hp: &Hyperparameters) -> bool {
        self.rebuild_from_memory(Some(hp))
    }

    /// Rebuilds the posterior from the BVs and window with the current hyperparameters
    /// (recovery from numerical breakdown; also prunes BVs that became redundant).
    pub fn rebuild_posterior(&mut self) -> bool {
        self.rebuild_from_memory(None)
    }

    fn rebuild_from_memory(&mut self, hp: Option<&Hyperparameters>) -> bool {
        if hp.is_some_and(|hp| !self.accepts(hp)) {
            return false;
        }
        let mut work = std::mem::take(&mut self.rebuild_work);
        if !work.fits(self.ld, self.settings.window) {
            work = RebuildWork::new(self.ld, self.settings.window, self.hp.n_in);
        }
        let (mut dx, mut dy) = (
            std::mem::take(&mut work.data_x),
            std::mem::take(&mut work.data_y),
        );
        let n = collect_data(self, &mut dx, &mut dy);
        let ok = self.rebuild_impl(hp, &dx, &dy, n, &mut work);
        work.data_x = dx;
        work.data_y = dy;
        self.rebuild_work = work;
        ok
    }

    /// Replaces the hyperparameters by `hp` and rebuilds the posterior from the `n_data`
    /// row-major samples `data_x` (normalised) with residual targets `data_y`. Returns
    /// `false`, leaving the model unchanged, if a factorisation fails.
    pub fn rebuild_with(
        &mut self,
        hp: &Hyperparameters,
        data_x: &[f64],
        data_y: &[f64],
        n_data: usize,
    ) -> bool {
        let d = self.hp.n_in;
        if !self.accepts(hp)
            || data_x.len() < n_data * d
            || data_y.len() < n_data
            || !all_finite(&data_x[..n_data * d])
            || !all_finite(&data_y[..n_data])
        {
            return false;
        }
        let mut work = std::mem::take(&mut self.rebuild_work);
        if !work.fits(self.ld, self.settings.window) {
            work = RebuildWork::new(self.ld, self.settings.window, self.hp.n_in);
        }
        let ok = self.rebuild_impl(Some(hp), data_x, data_y, n_data, &mut work);
        self.rebuild_work = work;
        ok
    }

    /// Whether `hp` can replace the hyperparameters in use: the same shape, every value
    /// finite, a finite positive kernel and noise.
    fn accepts(&self, hp: &Hyperparameters) -> bool {
        hp.n_in == self.hp.n_in
            && hp.kind == self.hp.kind
            && hp.log_lengthscales.len() == self.hp.log_lengthscales.len()
            && hyperparameters_ok(hp, self.hp.n_in)
    }

    fn rebuild_impl(
        &mut self,
        hp: Option<&Hyperparameters>,
        data_x: &[f64],
        data_y: &[f64],
        n_data: usize,
        work: &mut RebuildWork,
    ) -> bool {
        // A resumable swap in progress shares this scratch: it starts again (or, if
        // only its replay was left, ends: this rebuild has learned those samples).
        work.job = match work.job {
            Job::Replay { .. } => Job::Done,
            _ => Job::Idle,
        };
        let ld = self.ld;
        let d = self.hp.n_in;
        let sn2 = hp.unwrap_or(&self.hp).noise_variance();
        work.kernel.set_from(hp.unwrap_or(&self.hp));
        let kern = &work.kernel;
        let sf2 = kern.diag();
        let jitter = self.settings.jitter;
        let threshold = novelty_threshold(self.settings.novelty, sf2, sn2);
        // Greedy selection of the BVs that stay, with the Cholesky factor of their K_B.
        let mut m = 0;
        for i in 0..self.n {
            let bi = &self.bv[i * d..(i + 1) * d];
            for (j, &s) in work.sel[..m].iter().enumerate() {
                work.v[j] = kern.eval(&self.bv[s * d..(s + 1) * d], bi);
            }
            let pivot = cholesky::border(&work.lb, ld, m, &mut work.v, sf2 * (1.0 + jitter));
            if pivot >= threshold || (m == 0 && pivot > 0.0) {
                cholesky::append(&mut work.lb, ld, m, &work.v, pivot);
                work.sel[m] = i;
                m += 1;
            }
        }
        if m == 0 {
            return false;
        }
        // Q = K_B^{-1}.
        cholesky::inverse(&work.lb, ld, m, &mut work.qt, ld);
        // B_w = I + sn^-2 sum v v^T, b = sn^-2 sum v y.
        for j in 0..m {
            work.lw[j * ld..j * ld + m].fill(0.0);
            work.lw[j + j * ld] = 1.0;
        }
        work.b[..m].fill(0.0);
        for t in 0..n_data {
            let xt = &data_x[t * d..(t + 1) * d];
            for (j, &s) in work.sel[..m].iter().enumerate() {
                work.v[j] = kern.eval(&self.bv[s * d..(s + 1) * d], xt);
            }
            cholesky::solve_lower(&work.lb, ld, m, &mut work.v[..m]);
            linalg::sym_rank1(&mut work.lw, ld, m, 1.0 / sn2, &work.v);
            let c = data_y[t] / sn2;
            for (b, v) in work.b[..m].iter_mut().zip(&work.v[..m]) {
                *b += c * v;
            }
        }
        if !cholesky::factor(&mut work.lw, ld, m) {
            return false;
        }
        work.solve_alpha(m);
        work.correction_g(m);
        let (mag_c, mag_q) = (work.correction_c(m), block_max_abs(&work.qt, ld, m));
        if !(max_abs(&work.b[..m]) <= MAX_STATE && mag_c <= MAX_STATE && mag_q <= MAX_STATE) {
            return false;
        }
        // Commit.
        for (j, &s) in work.sel[..m].iter().enumerate() {
            if s != j {
                self.bv.copy_within(s * d..(s + 1) * d, j * d);
                self.bv_target[j] = self.bv_target[s];
                self.bv_id[j] = self.bv_id[s];
            }
        }
        self.n = m;
        self.alpha[..m].copy_from_slice(&work.b[..m]);
        for j in 0..m {
            self.c[j * ld..j * ld + m].copy_from_slice(&work.ct[j * ld..j * ld + m]);
            self.q[j * ld..j * ld + m].copy_from_slice(&work.qt[j * ld..j * ld + m]);
        }
        if let Some(hp) = hp {
            self.hp.assign(hp);
            self.kernel.set_from(hp);
            self.counters.swaps += 1;
        }
        self.mag_c = mag_c;
        self.mag_q = mag_q;
        true
    }
}

impl SparseOnlineGp {
    /// Swaps `hp` in as [`SparseOnlineGp::swap_hyperparameters`] does, in resumable work
    /// units of about `budget` floating-point operations per call (at least one unit;
    /// `u64::MAX`: all of them now; see the module documentation). Returns `None` while
    /// work is pending (call again with the same `hp`), `Some(true)` once `hp` is in use
    /// and the samples learned meanwhile have been learned again, `Some(false)` if the
    /// swap was refused (a factorisation failed or a quantity would exceed
    /// [`MAX_STATE`]; the model is as it would have been without the swap). The model
    /// may be updated and used between calls. Allocation-free.
    pub fn swap_resume(&mut self, hp: &Hyperparameters, budget: u64) -> Option<bool> {
        if self.rebuild_work.kind == JobKind::Recovery && self.rebuild_work.job != Job::Idle {
            // A broken posterior is being rebuilt: that comes first (the swap starts
            // once it is done).
            self.advance_job(None, budget);
            return None;
        }
        if self.rebuild_work.job == Job::Idle {
            self.rebuild_work.kind = JobKind::Swap;
            self.rebuild_work.job = Job::Begin;
        }
        self.advance_job(Some(hp), budget)
    }

    /// Runs the job in progress (a swap to `hp`, or with `None` a recovery) for about
    /// `budget` flops (at least one unit); as [`SparseOnlineGp::swap_resume`].
    pub(crate) fn advance_job(
        &mut self,
        hp: Option<&Hyperparameters>,
        budget: u64,
    ) -> Option<bool> {
        let mut spent = 0u64;
        loop {
            match self.rebuild_work.job {
                Job::Idle => return Some(false),
                Job::Done => {
                    self.rebuild_work.job = Job::Idle;
                    return Some(true);
                }
                Job::Replay { next, end } => {
                    if next > end {
                        // A swap's replay finished by the updates: its end is reported
                        // to the next `swap_resume`.
                        let swap = self.rebuild_work.kind == JobKind::Swap;
                        self.rebuild_work.job = if swap && hp.is_none() {
                            Job::Done
                        } else {
                            Job::Idle
                        };
                        return Some(true);
                    }
                    let cost = self.replay_cost();
                    if spent > 0 && spent.saturating_add(cost) > budget {
                        return None;
                    }
                    spent = spent.saturating_add(cost);
                    // (`next > end` marks the end, also at `u64::MAX`.)
                    self.rebuild_work.job = if next < end {
                        Job::Replay {
                            next: next + 1,
                            end,
                        }
                    } else {
                        Job::Replay { next: 1, end: 0 }
                    };
                    self.replay(next);
                }
                _ => {
                    let mut work = std::mem::take(&mut self.rebuild_work);
                    if !work.fits(self.ld, self.settings.window) {
                        work = RebuildWork::new(self.ld, self.settings.window, self.hp.n_in);
                    }
                    let own = work.hp.take();
                    let r = match (work.kind, hp) {
                        (JobKind::Swap, Some(hp)) => {
                            self.swap_units(hp, budget, &mut spent, &mut work)
                        }
                        (JobKind::Recovery, _) => match &own {
                            Some(own) => self.swap_units(own, budget, &mut spent, &mut work),
                            None => Some(false),
                        },
                        // A swap without its hyperparameters: not this caller's job.
                        (JobKind::Swap, None) => None,
                    };
                    work.hp = own;
                    let stop = r != Some(true) || work.job == Job::Idle;
                    self.rebuild_work = work;
                    if stop {
                        return r;
                    }
                }
            }
        }
    }

    /// Work of replaying one sample (an update), in floating-point operations.
    fn replay_cost(&self) -> u64 {
        let (m, d) = (self.n as u64 + 1, self.hp.n_in as u64);
        6 * m * m + 3 * m * d
    }

    /// Learns the window sample with id `id` again (if the window still holds it),
    /// without counting it or adding it to the window a second time.
    fn replay(&mut self, id: u64) {
        let w = &self.window;
        let Some(t) = (0..w.len()).find(|&t| w.get(t).2 == id) else {
            return;
        };
        let mut xr = std::mem::take(&mut self.rebuild_work.xr);
        let (x, y, _) = self.window.get(t);
        xr.copy_from_slice(x);
        self.replay_id = Some(id);
        if self.prepare(&xr, y, None).is_ok() {
            self.commit(&xr, y);
        }
        self.replay_id = None;
        self.rebuild_work.xr = xr;
    }

    /// Runs the units before the replay, within `budget` (at least one per call).
    /// `Some(true)`: committed, `None`: paused, `Some(false)`: refused.
    fn swap_units(
        &mut self,
        hp: &Hyperparameters,
        budget: u64,
        spent: &mut u64,
        w: &mut RebuildWork,
    ) -> Option<bool> {
        let (ld, d) = (self.ld, self.hp.n_in);
        let (dd, m_cap) = (d as u64, (self.n as u64).max(1));
        loop {
            let cost = match w.job {
                Job::Begin => 3 * (ld as u64 + w.data_y.len() as u64) * (dd + m_cap),
                Job::Select { m, .. } => 3 * m as u64 * dd + (m * m) as u64 + dd,
                Job::Inverse { m } => (m * m * m) as u64,
                Job::Data { m, .. } => 3 * m as u64 * dd + 3 * (m * m) as u64,
                Job::Factor { m } => (m * m * m) as u64 / 3 + 4 * (m * m) as u64,
                Job::Correct { m } => 2 * (m * m * m) as u64,
                Job::Commit { m } => (m * m * m) as u64 + 4 * (m * m) as u64,
                Job::Replay { .. } | Job::Done => return Some(true),
                Job::Idle => return Some(false),
            };
            if *spent > 0 && spent.saturating_add(cost) > budget {
                return None;
            }
            *spent = spent.saturating_add(cost);
            let sn2 = hp.noise_variance();
            match w.job {
                Job::Begin => {
                    if !self.accepts(hp) {
                        w.job = Job::Idle;
                        return Some(false);
                    }
                    w.kernel.set_from(hp);
                    let (mut dx, mut dy) =
                        (std::mem::take(&mut w.data_x), std::mem::take(&mut w.data_y));
                    let n_data = collect_data(self, &mut dx, &mut dy);
                    w.data_x = dx;
                    w.data_y = dy;
                    w.ids[..self.n].copy_from_slice(&self.bv_id[..self.n]);
                    w.snapshot = Snapshot {
                        n_data,
                        n_bv: self.n,
                        last_id: self.counters.updates,
                    };
                    if self.n == 0 {
                        w.job = Job::Idle;
                        return Some(false);
                    }
                    w.job = Job::Select { next: 0, m: 0 };
                }
                Job::Select { next, mut m } => {
                    let sf2 = w.kernel.diag();
                    let threshold = novelty_threshold(self.settings.novelty, sf2, sn2);
                    let bi = &w.data_x[next * d..(next + 1) * d];
                    for (j, &s) in w.sel[..m].iter().enumerate() {
                        w.v[j] = w.kernel.eval(&w.data_x[s * d..(s + 1) * d], bi);
                    }
                    let diag = sf2 * (1.0 + self.settings.jitter);
                    let pivot = cholesky::border(&w.lb, ld, m, &mut w.v, diag);
                    if pivot >= threshold || (m == 0 && pivot > 0.0) {
                        cholesky::append(&mut w.lb, ld, m, &w.v, pivot);
                        w.sel[m] = next;
                        m += 1;
                    }
                    w.job = if next + 1 < w.snapshot.n_bv {
                        Job::Select { next: next + 1, m }
                    } else if m == 0 {
                        w.job = Job::Idle;
                        return Some(false);
                    } else {
                        Job::Inverse { m }
                    };
                }
                Job::Inverse { m } => {
                    cholesky::inverse(&w.lb, ld, m, &mut w.job_q, ld);
                    for j in 0..m {
                        w.lw[j * ld..j * ld + m].fill(0.0);
                        w.lw[j + j * ld] = 1.0;
                    }
                    w.b[..m].fill(0.0);
                    w.job = Job::Data { next: 0, m };
                }
                Job::Data { next, m } => {
                    let xt = &w.data_x[next * d..(next + 1) * d];
                    for j in 0..m {
                        let s = w.sel[j];
                        w.v[j] = w.kernel.eval(&w.data_x[s * d..(s + 1) * d], xt);
                    }
                    cholesky::solve_lower(&w.lb, ld, m, &mut w.v[..m]);
                    linalg::sym_rank1(&mut w.lw, ld, m, 1.0 / sn2, &w.v);
                    let c = w.data_y[next] / sn2;
                    for (b, v) in w.b[..m].iter_mut().zip(&w.v[..m]) {
                        *b += c * v;
                    }
                    w.job = if next + 1 < w.snapshot.n_data {
                        Job::Data { next: next + 1, m }
                    } else {
                        Job::Factor { m }
                    };
                }
                Job::Factor { m } => {
                    if !cholesky::factor(&mut w.lw, ld, m) {
                        w.job = Job::Idle;
                        return Some(false);
                    }
                    w.solve_alpha(m);
                    w.job = Job::Correct { m };
                }
                Job::Correct { m } => {
                    w.correction_g(m);
                    w.job = Job::Commit { m };
                }
                Job::Commit { m } => {
                    let (mag_c, mag_q) = (w.correction_c(m), block_max_abs(&w.job_q, ld, m));
                    if !(max_abs(&w.b[..m]) <= MAX_STATE
                        && mag_c <= MAX_STATE
                        && mag_q <= MAX_STATE)
                    {
                        w.job = Job::Idle;
                        return Some(false);
                    }
                    for (j, &s) in w.sel[..m].iter().enumerate() {
                        self.bv[j * d..(j + 1) * d].copy_from_slice(&w.data_x[s * d..(s + 1) * d]);
                        self.bv_target[j] = w.data_y[s];
                        self.bv_id[j] = w.ids[s];
                    }
                    self.n = m;
                    self.alpha[..m].copy_from_slice(&w.b[..m]);
                    for j in 0..m {
                        self.c[j * ld..j * ld + m].copy_from_slice(&w.ct[j * ld..j * ld + m]);
                        self.q[j * ld..j * ld + m].copy_from_slice(&w.job_q[j * ld..j * ld + m]);
                    }
                    if w.kind == JobKind::Swap {
                        self.hp.assign(hp);
                        self.kernel.set_from(hp);
                        self.counters.swaps += 1;
                    } else {
                        self.counters.recoveries += 1;
                    }
                    self.mag_c = mag_c;
                    self.mag_q = mag_q;
                    w.job = match w.snapshot.last_id.checked_add(1) {
                        Some(next) => Job::Replay {
                            next,
                            end: self.counters.updates,
                        },
                        None => Job::Replay { next: 1, end: 0 },
                    };
                    return Some(true);
                }
                Job::Replay { .. } | Job::Done => return Some(true),
                Job::Idle => return Some(false),
            }
        }
    }
}
