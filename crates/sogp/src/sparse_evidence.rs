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
//!
//! ## Resumable evaluation
//!
//! One evaluation on the 135 points of a 35-BV SOGP with its window (18 inputs) is about
//! 1.5 million floating-point operations: more than the slack of a 1 kHz control tick.
//! So an evaluation is a sequence of small work units that can be spread over ticks:
//! [`SparseWorkspace::begin`] fixes the objective, hyperparameters and sizes, and each
//! [`SparseWorkspace::resume`] runs units until the next one would exceed its budget
//! (in approximate floating-point operations, so that the split is the same on every
//! machine and in every run), always at least one. The units are the columns of the two
//! Cholesky factorisations, the rows of `K_M`, and the points of the four passes over
//! the data (kernel row, `V`, `g` and `A_w`; `W_b` and `beta`; `Sigma^{-1} y`, `R_nn`,
//! `P` and `B`; `S` and the gradient terms), then the rows of the `Z`-pair gradient
//! terms. [`SparseWorkspace::nlml`] is one evaluation with an unlimited budget: the
//! same units in the same order, so the result is the same bit for bit however the
//! evaluation was split. Nothing allocates after construction.

use serde::{Deserialize, Serialize};

use crate::cholesky;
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

/// Which gradients an evaluation computes besides the value.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Gradients {
    /// With respect to the log-hyperparameters ([`Hyperparameters::to_params`]).
    pub theta: bool,
    /// With respect to the inducing inputs `Z` (row-major `M x D`).
    pub z: bool,
}

impl Gradients {
    /// The value only.
    pub const NONE: Gradients = Gradients {
        theta: false,
        z: false,
    };
    /// Value and hyperparameter gradient (SOGP's online learning).
    pub const THETA: Gradients = Gradients {
        theta: true,
        z: false,
    };
    /// Value and both gradients (SPGP's joint optimisation).
    pub const ALL: Gradients = Gradients {
        theta: true,
        z: true,
    };

    fn any(self) -> bool {
        self.theta || self.z
    }
}

/// Where an evaluation is.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
enum Stage {
    /// No evaluation in progress.
    #[default]
    Idle,
    /// Column `next` of `K_M`.
    KernelRows,
    /// Column `next` of the Cholesky factor `L` of `K_M`.
    FactorL,
    /// Point `next`: `U`, `V`, `g`, `Vb`, `yb`, and its part of `A_w`.
    Pass1,
    /// Column `next` of `L_A`.
    FactorA,
    /// Point `next`: `W_b` and `beta`.
    Pass2,
    /// Point `next`: `(Sigma^{-1} y)_n`, `R_nn`, `B Sigma^{-1}`, `B`, `B beta`.
    Pass3,
    /// Point `next`: `P`, `S`, and the point's gradient terms.
    Pass4,
    /// Row `next` of the `Z`-pair gradient terms.
    Pairs,
}

/// The state of the evaluation in progress.
#[derive(Debug, Clone, Default)]
struct Job {
    stage: Stage,
    next: usize,
    objective: SparseObjective,
    grads: Gradients,
    m: usize,
    n: usize,
    jitter: f64,
    sf2: f64,
    sn2: f64,
    s_flag: f64,
    v_flag: f64,
    sum_resid: f64,
    sum_log_g: f64,
    ybyb: f64,
    trace_r: f64,
    sum_cn: f64,
    g_sf: f64,
    value: f64,
}

/// Approximate floating-point operations of one `exp`.
const EXP_COST: usize = 20;
/// Points per work unit of the passes with triangular solves (their substitution
/// chains run side by side, see [`cholesky::solve_lower_multi`]).
const BLOCK: usize = 4;

/// Scratch memory for sparse likelihood evaluations on up to `n_max` points with up to
/// `m_max` inducing inputs, and the state of a resumable evaluation.
#[derive(Debug, Clone)]
pub struct SparseWorkspace {
    n_max: usize,
    m_max: usize,
    hp: Hyperparameters,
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
    /// `Z` transposed (`D x M`), so that a kernel row is a vector loop over `M`.
    zt: Vec<f64>,
    dist: Vec<f64>,
    /// `1 / L_jj` and `1 / L_A,jj`.
    inv_l: Vec<f64>,
    inv_la: Vec<f64>,
    grad_ls: Vec<f64>,
    grad_theta: Vec<f64>,
    grad_z: Vec<f64>,
    job: Job,
}

impl SparseWorkspace {
    /// A workspace for `n_max` points, `m_max` inducing inputs, dimension `n_in`.
    pub fn new(n_max: usize, m_max: usize, n_in: usize) -> Self {
        let mm = m_max * m_max;
        let mn = m_max * n_max;
        Self {
            n_max,
            m_max,
            hp: Hyperparameters {
                kind: KernelKind::SeArd,
                n_in,
                log_signal: 0.0,
                log_lengthscales: vec![0.0; n_in],
                log_noise_excess: 0.0,
                noise_floor: 0.0,
            },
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
            zt: vec![0.0; m_max * n_in],
            dist: vec![0.0; m_max],
            inv_l: vec![0.0; m_max],
            inv_la: vec![0.0; m_max],
            grad_ls: vec![0.0; n_in],
            grad_theta: vec![0.0; n_in + 2],
            grad_z: vec![0.0; m_max * n_in],
            job: Job::default(),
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
    /// `grad_z` with respect to `z` (row-major, `m x D`). One whole evaluation
    /// ([`SparseWorkspace::begin`], then [`SparseWorkspace::resume`] without a budget).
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
        let grads = Gradients {
            theta: grad_theta.is_some(),
            z: grad_z.is_some(),
        };
        self.begin(objective, hp, m, n, jitter, grads)?;
        let value = match self.resume(z, x, y, u64::MAX) {
            Some(r) => r?,
            None => unreachable!("an unlimited budget finishes the evaluation"),
        };
        if let Some(gt) = grad_theta {
            let np = hp.n_params();
            gt[..np].copy_from_slice(&self.grad_theta[..np]);
        }
        if let Some(gz) = grad_z {
            let md = m * hp.n_in;
            gz[..md].copy_from_slice(&self.grad_z[..md]);
        }
        Ok(value)
    }

    /// Starts an evaluation of `objective` at `hp` on `n` points with `m` inducing
    /// inputs (the data are passed to every [`SparseWorkspace::resume`] and must not
    /// change until the evaluation is done). Abandons any evaluation in progress. Errors
    /// if the sizes exceed the workspace or `hp` has another input dimension.
    pub fn begin(
        &mut self,
        objective: SparseObjective,
        hp: &Hyperparameters,
        m: usize,
        n: usize,
        jitter: f64,
        grads: Gradients,
    ) -> Result<()> {
        if n > self.n_max || m > self.m_max || m == 0 || hp.n_in != self.hp.n_in {
            return Err(GpError::InvalidData(format!(
                "sparse evaluation of {n} points, {m} inducing inputs, {} inputs does not \
                 fit a workspace of {} points, {} inducing inputs, {} inputs",
                hp.n_in, self.n_max, self.m_max, self.hp.n_in
            )));
        }
        self.hp.assign(hp);
        self.kernel.set_from(hp);
        let (s_flag, v_flag) = objective.flags();
        self.job = Job {
            stage: Stage::KernelRows,
            next: 0,
            objective,
            grads,
            m,
            n,
            jitter,
            sf2: self.kernel.diag(),
            sn2: hp.noise_variance(),
            s_flag,
            v_flag,
            ..Job::default()
        };
        Ok(())
    }

    /// Whether an evaluation is in progress (begun and not finished).
    pub fn is_busy(&self) -> bool {
        self.job.stage != Stage::Idle
    }

    /// The objective being evaluated, or last evaluated.
    pub fn objective(&self) -> SparseObjective {
        self.job.objective
    }

    /// Continues the evaluation begun with [`SparseWorkspace::begin`] on inducing inputs
    /// `z`, points `x` and targets `y`: runs work units until the next one would take
    /// the operations done in this call above `budget` (at least one unit runs). Returns
    /// `None` while work remains, then the value (the gradients asked for are in
    /// [`SparseWorkspace::grad_theta`] and [`SparseWorkspace::grad_z`]); an error if a
    /// factorisation fails or nothing was begun. Allocation-free.
    pub fn resume(&mut self, z: &[f64], x: &[f64], y: &[f64], budget: u64) -> Option<Result<f64>> {
        let (m, n, d) = (self.job.m, self.job.n, self.hp.n_in);
        if self.job.stage != Stage::Idle && (z.len() < m * d || x.len() < n * d || y.len() < n) {
            self.job.stage = Stage::Idle;
            return Some(Err(GpError::InvalidData(format!(
                "sparse evaluation needs {m} x {d} inducing inputs and {n} points"
            ))));
        }
        let mut spent = 0u64;
        loop {
            let stage = self.job.stage;
            let (cost, count) = match stage {
                Stage::Idle => {
                    return Some(Err(GpError::InvalidData(
                        "no sparse evaluation in progress (call begin first)".into(),
                    )));
                }
                Stage::KernelRows => ((3 * m * d / 2 + EXP_COST * m / 2 + 2 * m) as u64, m),
                Stage::FactorL | Stage::FactorA => (0, m),
                Stage::Pass1 => ((3 * m * d + 2 * m * m + EXP_COST * m + 4 * m) as u64, n),
                Stage::Pass2 => ((m * m + 2 * m) as u64, n),
                Stage::Pass3 => ((3 * m * m + 8 * m) as u64, n),
                Stage::Pass4 => {
                    let z_terms = if self.job.grads.z { 3 * m * d } else { 0 };
                    ((2 * m * m + 6 * m + 3 * m * d + z_terms) as u64, n)
                }
                Stage::Pairs => {
                    let z_terms = if self.job.grads.z { 3 * m * d } else { 0 };
                    ((3 * m * d / 2 + 2 * m + z_terms) as u64, m)
                }
            };
            let blocked = matches!(stage, Stage::Pass1 | Stage::Pass2 | Stage::Pass3);
            let count = if blocked {
                count.div_ceil(BLOCK)
            } else {
                count
            };
            while self.job.next < count {
                let k = self.job.next;
                let (t0, len) = (k * BLOCK, BLOCK.min(n.saturating_sub(k * BLOCK)));
                let c = match stage {
                    // Step k of a right-looking Cholesky touches the trailing block.
                    Stage::FactorL | Stage::FactorA => ((m - k) * (m - k) + m) as u64,
                    _ if blocked => cost * len as u64,
                    _ => cost,
                };
                if spent > 0 && spent.saturating_add(c) > budget {
                    return None;
                }
                spent = spent.saturating_add(c);
                let ok = match stage {
                    Stage::KernelRows => {
                        self.kernel_row(z, k);
                        true
                    }
                    Stage::FactorL => cholesky::factor_step(&mut self.l, self.m_max, m, k),
                    Stage::Pass1 => {
                        self.pass1(x, y, t0, len);
                        true
                    }
                    Stage::FactorA => cholesky::factor_step(&mut self.la, self.m_max, m, k),
                    Stage::Pass2 => {
                        self.pass2(t0, len);
                        true
                    }
                    Stage::Pass3 => {
                        self.pass3(t0, len);
                        true
                    }
                    Stage::Pass4 => {
                        self.pass4(z, x, k);
                        true
                    }
                    Stage::Pairs => {
                        self.pairs(z, k);
                        true
                    }
                    Stage::Idle => unreachable!(),
                };
                if !ok {
                    self.job.stage = Stage::Idle;
                    return Some(Err(GpError::NotPositiveDefinite(match stage {
                        Stage::FactorL => "K_M + jitter",
                        _ => "sn^2 I + Vb Vb^T",
                    })));
                }
                self.job.next += 1;
            }
            self.job.next = 0;
            self.job.stage = match stage {
                Stage::KernelRows => Stage::FactorL,
                Stage::FactorL => {
                    for j in 0..m {
                        self.inv_l[j] = 1.0 / self.l[j + j * self.m_max];
                    }
                    self.start_pass1();
                    Stage::Pass1
                }
                Stage::Pass1 => Stage::FactorA,
                Stage::FactorA => {
                    for j in 0..m {
                        self.inv_la[j] = 1.0 / self.la[j + j * self.m_max];
                    }
                    self.beta_a[..m].fill(0.0);
                    Stage::Pass2
                }
                Stage::Pass2 => {
                    self.finish_value();
                    if !self.job.grads.any() {
                        self.job.stage = Stage::Idle;
                        return Some(Ok(self.job.value));
                    }
                    self.b_beta[..m].fill(0.0);
                    Stage::Pass3
                }
                Stage::Pass3 => {
                    self.start_pass4();
                    Stage::Pass4
                }
                Stage::Pass4 => Stage::Pairs,
                Stage::Pairs => {
                    self.finish_gradients();
                    self.job.stage = Stage::Idle;
                    return Some(Ok(self.job.value));
                }
                Stage::Idle => unreachable!(),
            };
        }
    }

    /// The gradient with respect to the log-hyperparameters of the last finished
    /// evaluation that asked for it ([`Hyperparameters::n_params`] values).
    pub fn grad_theta(&self) -> &[f64] {
        &self.grad_theta[..self.hp.n_params()]
    }

    /// The gradient with respect to `Z` (row-major `m x D`) of the last finished
    /// evaluation that asked for it.
    pub fn grad_z(&self) -> &[f64] {
        &self.grad_z[..self.job.m * self.hp.n_in]
    }

    /// Column `j` of `K_M` (both triangles), its part of `L`'s input, and of `Z^T`.
    fn kernel_row(&mut self, z: &[f64], j: usize) {
        let (m, d, ld) = (self.job.m, self.hp.n_in, self.m_max);
        let zj = &z[j * d..(j + 1) * d];
        for (dd, &v) in zj.iter().enumerate() {
            self.zt[dd * ld + j] = v;
        }
        self.km[j + j * ld] = self.job.sf2 * (1.0 + self.job.jitter);
        for i in j + 1..m {
            let k = self.kernel.eval(&z[i * d..(i + 1) * d], zj);
            self.km[i + j * ld] = k;
            self.km[j + i * ld] = k;
        }
        for i in j..m {
            self.l[i + j * ld] = self.km[i + j * ld];
        }
    }

    fn start_pass1(&mut self) {
        let (m, ld) = (self.job.m, self.m_max);
        for j in 0..m {
            self.la[j * ld..j * ld + m].fill(0.0);
            self.la[j + j * ld] = self.job.sn2;
        }
        self.job.sum_resid = 0.0;
        self.job.sum_log_g = 0.0;
        self.job.ybyb = 0.0;
    }

    /// Points `t0..t0 + len`: `U_t` (a vector loop over the inducing inputs),
    /// `V_t = L^{-1} U_t`, `q_tt`, `g_t`, `Vb_t`, `yb_t`, and `A_w += Vb_t Vb_t^T` (lower
    /// triangle).
    fn pass1(&mut self, x: &[f64], y: &[f64], t0: usize, len: usize) {
        let (m, d, ld) = (self.job.m, self.hp.n_in, self.m_max);
        let (sf2, sn2) = (self.job.sf2, self.job.sn2);
        for t in t0..t0 + len {
            let xt = &x[t * d..(t + 1) * d];
            let dist = &mut self.dist[..m];
            dist.fill(0.0);
            for (dd, &xd) in xt.iter().enumerate() {
                let w = self.kernel.inv_sq_lengthscales[dd];
                let zrow = &self.zt[dd * ld..dd * ld + m];
                for (r, &zv) in dist.iter_mut().zip(zrow) {
                    let diff = xd - zv;
                    *r += diff * diff * w;
                }
            }
            let col = t * ld;
            for i in 0..m {
                let k = sf2 * (-0.5 * dist[i]).exp();
                self.u[col + i] = k;
                self.v[col + i] = k;
            }
        }
        let block = &mut self.v[t0 * ld..(t0 + len - 1) * ld + m];
        cholesky::solve_lower_multi(&self.l, ld, m, &self.inv_l, block, ld, len);
        for t in t0..t0 + len {
            let col = t * ld;
            let qnn = linalg::dot(&self.v[col..col + m], &self.v[col..col + m]);
            let resid = (sf2 - qnn).max(0.0);
            self.job.sum_resid += resid;
            let g = 1.0 + self.job.s_flag * resid / sn2;
            self.g[t] = g;
            self.job.sum_log_g += g.ln();
            let sg = g.sqrt();
            let ybt = y[t] / sg;
            self.yb[t] = ybt;
            self.job.ybyb += ybt * ybt;
            let inv_sg = 1.0 / sg;
            for i in 0..m {
                self.wb[col + i] = self.v[col + i] * inv_sg;
            }
            let w = &self.wb[col..col + m];
            for j in 0..m {
                let vj = w[j];
                let la_col = &mut self.la[j * ld + j..j * ld + m];
                for (a, &vi) in la_col.iter_mut().zip(&w[j..]) {
                    *a += vi * vj;
                }
            }
        }
    }

    /// Points `t0..t0 + len`: `W_b,t = L_A^{-1} Vb_t`, `beta += W_b,t yb_t`.
    fn pass2(&mut self, t0: usize, len: usize) {
        let (m, ld) = (self.job.m, self.m_max);
        let block = &mut self.wb[t0 * ld..(t0 + len - 1) * ld + m];
        cholesky::solve_lower_multi(&self.la, ld, m, &self.inv_la, block, ld, len);
        for t in t0..t0 + len {
            let col = t * ld;
            let ybt = self.yb[t];
            for (b, &w) in self.beta_a[..m].iter_mut().zip(&self.wb[col..col + m]) {
                *b += w * ybt;
            }
        }
    }

    fn finish_value(&mut self) {
        let (m, n, ld) = (self.job.m, self.job.n, self.m_max);
        let j = &self.job;
        let sn2 = j.sn2;
        let mut value = 0.0;
        for i in 0..m {
            value += self.la[i + i * ld].ln();
        }
        let bb = linalg::dot(&self.beta_a[..m], &self.beta_a[..m]);
        value += 0.5 * (n as f64 - m as f64) * sn2.ln()
            + (j.ybyb - bb) / (2.0 * sn2)
            + 0.5 * j.sum_log_g
            + 0.5 * n as f64 * LN_2PI
            + j.v_flag * j.sum_resid / (2.0 * sn2);
        self.job.value = value;
        self.job.trace_r = 0.0;
        self.job.sum_cn = 0.0;
    }

    /// Points `t0..t0 + len`: `beta_t = (Sigma^{-1} y)_t`, `R_tt`, the column `t` of
    /// `B Sigma^{-1} = L^{-T} L_A^{-T} W_b D_g^{-1/2}` and of `B = L^{-T} V`, and
    /// `B beta`.
    fn pass3(&mut self, t0: usize, len: usize) {
        let (m, ld) = (self.job.m, self.m_max);
        let sn2 = self.job.sn2;
        for t in t0..t0 + len {
            let col = t * ld;
            let wcol = &self.wb[col..col + m];
            let gt = self.g[t];
            let sg = gt.sqrt();
            let bn = (self.yb[t] - linalg::dot(wcol, &self.beta_a[..m])) / (sn2 * sg);
            let sinv = (1.0 - linalg::dot(wcol, wcol)) / (sn2 * gt);
            self.beta_n[t] = bn;
            let r = sinv - bn * bn;
            self.r_nn[t] = r;
            self.job.trace_r += r;
            self.job.sum_cn += self.job.s_flag * r + self.job.v_flag / sn2;
            self.p[col..col + m].copy_from_slice(wcol);
        }
        let range = t0 * ld..(t0 + len - 1) * ld + m;
        let block = &mut self.p[range.clone()];
        cholesky::solve_lower_transpose_multi(&self.la, ld, m, &self.inv_la, block, ld, len);
        cholesky::solve_lower_transpose_multi(&self.l, ld, m, &self.inv_l, block, ld, len);
        let block = &mut self.v[range];
        cholesky::solve_lower_transpose_multi(&self.l, ld, m, &self.inv_l, block, ld, len);
        for t in t0..t0 + len {
            let col = t * ld;
            let inv_sg = 1.0 / self.g[t].sqrt();
            for v in self.p[col..col + m].iter_mut() {
                *v *= inv_sg;
            }
            let bn = self.beta_n[t];
            for (b, &v) in self.b_beta[..m].iter_mut().zip(&self.v[col..col + m]) {
                *b += v * bn;
            }
        }
    }

    fn start_pass4(&mut self) {
        let (m, d, ld) = (self.job.m, self.hp.n_in, self.m_max);
        for j in 0..m {
            self.s[j * ld..j * ld + m].fill(0.0);
        }
        self.job.g_sf = 0.0;
        self.grad_ls.fill(0.0);
        self.grad_z[..m * d].fill(0.0);
    }

    /// Point `t`: `P_t = (B Sigma^{-1})_t - (B beta) beta_t - B_t c_t`, `S += P_t B_t^T`,
    /// and the point's terms of the gradients (without the `1 / l_d^2` factors, applied
    /// at the end).
    fn pass4(&mut self, z: &[f64], x: &[f64], t: usize) {
        let (m, d, ld) = (self.job.m, self.hp.n_in, self.m_max);
        let col = t * ld;
        let cn = self.job.s_flag * self.r_nn[t] + self.job.v_flag / self.job.sn2;
        let bn = self.beta_n[t];
        let bcol = &self.v[col..col + m];
        let pcol = &mut self.p[col..col + m];
        for ((p, &bb), &b) in pcol.iter_mut().zip(&self.b_beta[..m]).zip(bcol) {
            *p -= bb * bn + b * cn;
        }
        let pcol = &self.p[col..col + m];
        for j in 0..m {
            let bj = bcol[j];
            let s_col = &mut self.s[j * ld..j * ld + m];
            for (s, &p) in s_col.iter_mut().zip(pcol) {
                *s += p * bj;
            }
        }
        let ucol = &self.u[col..col + m];
        self.job.g_sf += 2.0 * linalg::dot(pcol, ucol);
        let xt = &x[t * d..(t + 1) * d];
        let want_z = self.job.grads.z;
        for i in 0..m {
            let a = pcol[i] * ucol[i];
            let zi = &z[i * d..(i + 1) * d];
            for ((gl, &xv), &zv) in self.grad_ls.iter_mut().zip(xt).zip(zi) {
                let diff = xv - zv;
                *gl += a * diff * diff;
            }
            if want_z {
                let gz = &mut self.grad_z[i * d..(i + 1) * d];
                for ((g, &xv), &zv) in gz.iter_mut().zip(xt).zip(zi) {
                    *g += a * (xv - zv);
                }
            }
        }
    }

    /// Row `j` of the `Z`-pair terms: `-1/2 tr(S dK_M)` for the lengthscales (pairs
    /// `i > j`, counted once for both triangles) and for `Z`, and `S`'s part of `log sf`.
    fn pairs(&mut self, z: &[f64], j: usize) {
        let (m, d, ld) = (self.job.m, self.hp.n_in, self.m_max);
        self.job.g_sf -= linalg::dot(&self.s[j * ld..j * ld + m], &self.km[j * ld..j * ld + m]);
        let zj = &z[j * d..(j + 1) * d];
        for i in j + 1..m {
            let a = self.s[i + j * ld] * self.km[i + j * ld];
            let zi = &z[i * d..(i + 1) * d];
            for ((gl, &a_z), &b_z) in self.grad_ls.iter_mut().zip(zi).zip(zj) {
                let diff = a_z - b_z;
                *gl -= a * diff * diff;
            }
        }
        if self.job.grads.z {
            for i in 0..m {
                if i == j {
                    continue;
                }
                let a = self.s[i + j * ld] * self.km[i + j * ld];
                let zi = &z[i * d..(i + 1) * d];
                let gz = &mut self.grad_z[i * d..(i + 1) * d];
                for ((g, &a_z), &b_z) in gz.iter_mut().zip(zj).zip(zi) {
                    *g -= a * (a_z - b_z);
                }
            }
        }
    }

    fn finish_gradients(&mut self) {
        let (m, d) = (self.job.m, self.hp.n_in);
        let j = &self.job;
        let w = &self.kernel.inv_sq_lengthscales;
        for (g, &wd) in self.grad_ls.iter_mut().zip(w) {
            *g *= wd;
        }
        if j.grads.z {
            for row in self.grad_z[..m * d].chunks_exact_mut(d) {
                for (g, &wd) in row.iter_mut().zip(w) {
                    *g *= wd;
                }
            }
        }
        let gt = &mut self.grad_theta;
        // log sf: dU = 2U, dK_M = 2 K_M, dk_nn = 2 sf^2.
        gt[0] = j.g_sf + j.sf2 * j.sum_cn;
        match self.hp.kind {
            KernelKind::SeArd => gt[1..=d].copy_from_slice(&self.grad_ls),
            KernelKind::Se => gt[1] = self.grad_ls.iter().sum(),
        }
        let c_s = 0.5 * j.trace_r - j.v_flag * j.sum_resid / (2.0 * j.sn2 * j.sn2);
        gt[self.hp.n_params() - 1] = c_s * 2.0 * self.hp.noise_excess();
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
    fn a_split_evaluation_is_the_whole_one_bit_for_bit() {
        let (n, m, d) = (40, 7, 3);
        let x = data(n, d, 5);
        let y: Vec<f64> = (0..n).map(|i| x[3 * i].sin() * x[3 * i + 2]).collect();
        let z = data(m, d, 9);
        let hp =
            Hyperparameters::new(KernelKind::SeArd, d, &[0.8, 1.2, 2.0], 1.1, 0.05, 1e-4).unwrap();
        let np = hp.n_params();
        let mut ws = SparseWorkspace::new(n, m, d);
        for obj in [
            SparseObjective::Fitc,
            SparseObjective::Vfe,
            SparseObjective::Dtc,
        ] {
            let (mut gt, mut gz) = (vec![0.0; np], vec![0.0; m * d]);
            let whole = ws
                .nlml(
                    obj,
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
            for budget in [0u64, 300, 5_000, 50_000] {
                ws.begin(obj, &hp, m, n, 1e-6, Gradients::ALL).unwrap();
                let mut calls = 1;
                let value = loop {
                    match ws.resume(&z, &x, &y, budget) {
                        None => calls += 1,
                        Some(r) => break r.unwrap(),
                    }
                };
                assert!(!ws.is_busy());
                assert_eq!(value.to_bits(), whole.to_bits(), "{obj:?} budget {budget}");
                assert_eq!(ws.grad_theta(), &gt[..], "{obj:?} budget {budget}");
                assert_eq!(ws.grad_z(), &gz[..], "{obj:?} budget {budget}");
                if budget == 0 {
                    // One unit per call: K_M rows, two factorisations, four passes, pairs.
                    assert_eq!(calls, 4 * m + 3 * n.div_ceil(BLOCK) + n);
                }
            }
        }
        // Nothing begun, or data too short: errors, not panics.
        assert!(ws.resume(&z, &x, &y, 10).unwrap().is_err());
        ws.begin(SparseObjective::Vfe, &hp, m, n, 1e-6, Gradients::THETA)
            .unwrap();
        assert!(ws.resume(&z, &x[..d], &y, 10).unwrap().is_err());
        assert!(
            ws.begin(SparseObjective::Vfe, &hp, m + 1, n, 1e-6, Gradients::NONE)
                .is_err()
        );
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
