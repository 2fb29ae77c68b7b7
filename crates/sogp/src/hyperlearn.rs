//! Online hyperparameter learning for a SOGP (thesis 5.3; `docs/algorithms.md`, "SOGP").
//!
//! Hyperparameters learned for a full GP make a 35-BV SOGP worse as data grows; they must
//! be learned for the sparse model. A [`HyperLearner`] therefore runs NCG on the data the
//! sparse model actually keeps, the BV set plus a bounded window of recent samples (at
//! most `M + W` points), with the likelihood *of the sparse model*: by default the VFE
//! bound with the BVs as inducing inputs ([`LearnObjective::Vfe`]), so that the noise
//! variance must account for what `M` basis vectors cannot represent. (The exact evidence
//! of those few points, [`LearnObjective::Exact`], lets them be interpolated: the noise
//! collapses and the SOGP gets worse as data grows, the failure mode this avoids.) Steps
//! are resumable, with at most one likelihood evaluation each ([`HyperLearner::step`]). The SOGP keeps predicting with its
//! old hyperparameters until the optimisation finishes; then, if the evidence improved,
//! the best hyperparameters are swapped in and the posterior is rebuilt from the current
//! BVs and window ([`SparseOnlineGp::swap_hyperparameters`]). The next `step` starts a
//! new optimisation on fresh data, so the hyperparameters track the data as it grows.
//!
//! An optimisation works on a snapshot of the data taken when it starts, and spread over
//! hundreds of steps (one per output per `learn_step`, round robin) it can finish long
//! after that snapshot stopped describing the data: in a control loop at 1 Hz with three
//! outputs, 200 evaluations take 10 minutes. Two safeguards (both on by default) keep a
//! stale or overfitted result out of the model:
//!
//! - **Restart on growth** ([`GpConfig::restart_growth`]): while the data the SOGP keeps
//!   is still growing (the first `M + W` samples), a running optimisation is restarted on
//!   the current data once the BVs plus window hold `restart_growth` times the points it
//!   started on. Without it, the first optimisation starts as soon as 8 samples exist
//!   and fits `D + 2` hyperparameters to them (noise at the floor, lengthscales of
//!   hundreds), then spends minutes polishing that.
//! - **Validated swap** ([`GpConfig::validate_swap`]): when NCG stops, the objective of
//!   the new hyperparameters and of those in use are both evaluated on the *current* BVs
//!   and window, the data the rebuilt posterior will be computed from (two more
//!   evaluations, in bounded steps as every evaluation), and the new ones are swapped in only if they are better
//!   there. The comparison NCG itself makes is against its own start point on its own
//!   (old) snapshot, which says nothing about the data the model has now.
//!
//! Log-hyperparameters are confined to `|theta| <= 15` (outside, the objective reports
//! "not evaluable" and NCG backs off). With a trust region ([`GpConfig::hyper_trust`]
//! `= r`) they are confined instead to `theta_0 +- r` around the values the model started
//! from (and `|theta| <= 15`): NCG minimises `f(clamp(theta))`, which is flat in the
//! coordinates outside the box, so a direction that keeps pushing against it stops
//! there instead of being refused. Everything is preallocated: steps do not allocate.
//!
//! **Bounded steps.** A step does a bounded amount of work
//! ([`HyperLearner::step_with_budget`], in approximate floating-point operations;
//! [`GpConfig::learn_step_flops`] for [`crate::Sogp::learn_step`]): the sparse objectives
//! are evaluated in resumable work units ([`SparseWorkspace::resume`]), NCG is driven by
//! [`Ncg::ask`] and [`Ncg::tell`], and an evaluation that does not fit one step
//! continues in the next. The two validation evaluations are split the same way, and
//! so is the swap, a posterior rebuild ([`SparseOnlineGp::swap_resume`]). The exact
//! objective is always evaluated whole.

use serde::{Deserialize, Serialize};

use crate::config::GpConfig;
use crate::error::{Result, at_most, invalid_model};
use crate::evidence::EvidenceWorkspace;
use crate::init::initial_hyperparameters_into;
use crate::kernel::Hyperparameters;
use crate::ncg::{Ncg, NcgOptions, NcgStatus};
use crate::online::SparseOnlineGp;
use crate::online::check_hyperparameters;
use crate::rebuild::collect_data;
use crate::sparse_evidence::{Gradients, SparseObjective, SparseWorkspace};
use crate::stats::{OptimiseReport, finite_or_max};
use crate::trust::{MAX_LOG, clamp_into, flatten};

/// The objective online hyperparameter learning minimises (config key `learn_objective`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub enum LearnObjective {
    /// Titsias' variational bound with the BVs as inducing inputs (`"vfe"`, default).
    #[default]
    #[serde(rename = "vfe")]
    Vfe,
    /// FITC likelihood with the BVs as inducing inputs (`"fitc"`).
    #[serde(rename = "fitc")]
    Fitc,
    /// DTC (projected process) likelihood with the BVs as inducing inputs (`"dtc"`).
    #[serde(rename = "dtc")]
    Dtc,
    /// Exact GP evidence of the BVs and window (`"exact"`).
    #[serde(rename = "exact")]
    Exact,
}

impl LearnObjective {
    fn sparse(self) -> Option<SparseObjective> {
        match self {
            LearnObjective::Vfe => Some(SparseObjective::Vfe),
            LearnObjective::Fitc => Some(SparseObjective::Fitc),
            LearnObjective::Dtc => Some(SparseObjective::Dtc),
            LearnObjective::Exact => None,
        }
    }
}

/// Smallest jitter for `K_B` inside the sparse objectives.
const SPARSE_JITTER: f64 = 1e-6;

/// Smallest data set worth optimising on.
const MIN_POINTS: usize = 8;

fn default_true() -> bool {
    true
}

/// What a learning step did.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum LearnStatus {
    /// Fewer than 8 distinct samples: nothing to learn from yet.
    NotEnoughData,
    /// An optimisation, or the validation of its result, is in progress (one evaluation
    /// done).
    Running,
    /// An optimisation finished and its hyperparameters were swapped in.
    Swapped,
    /// An optimisation finished without improving the evidence (or the rebuild failed):
    /// the hyperparameters stay.
    Kept,
}

/// The evaluation under way.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
enum Pending {
    /// None.
    #[default]
    Idle,
    /// A sparse objective, resumed in the workspace.
    Sparse,
    /// Finished in one go (the exact objective, or a start that failed: `NaN`).
    Done(f64),
}

/// Which part of the validated swap comes next.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
enum Check {
    /// No swap pending.
    #[default]
    Idle,
    /// NCG has stopped: collect the current data and evaluate the new hyperparameters.
    New,
    /// Evaluate the hyperparameters in use on the same data and decide.
    Current,
    /// The new hyperparameters won: swap them in (a posterior rebuild, a step of its
    /// own).
    Swap,
}

/// Resumable NCG on the evidence of the BVs plus the window of one SOGP.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct HyperLearner {
    objective: LearnObjective,
    jitter: f64,
    ncg: Ncg,
    running: bool,
    trial: Hyperparameters,
    params: Vec<f64>,
    /// See [`GpConfig::hyper_trust`] (`None`: the box `|theta| <= 15` only).
    #[serde(default)]
    trust: Option<f64>,
    /// The log-hyperparameters the trust region is centred on: the start of the first
    /// optimisation (the hyperparameters in use, or the data-driven start).
    #[serde(default)]
    anchor: Vec<f64>,
    data_x: Vec<f64>,
    data_y: Vec<f64>,
    n_data: usize,
    /// The first `n_bv` data points are the BVs (the inducing inputs).
    n_bv: usize,
    /// Configuration for data-driven initial values, used by the first run only.
    auto_init: Option<GpConfig>,
    runs: u64,
    swaps: u64,
    last: Option<OptimiseReport>,
    /// See [`GpConfig::validate_swap`].
    #[serde(default = "default_true")]
    validate_swap: bool,
    /// See [`GpConfig::restart_growth`] (0: never).
    #[serde(default)]
    restart_growth: f64,
    /// BVs plus window samples when the running optimisation started.
    #[serde(default)]
    start_points: usize,
    /// The validated swap in progress.
    #[serde(default)]
    check: Check,
    /// Objective of the new hyperparameters on the current data (stage `Current`).
    #[serde(default)]
    check_new: f64,
    /// The last validation: objective of the new and of the hyperparameters in use on
    /// the data at the time of the swap.
    #[serde(default)]
    last_check: Option<(f64, f64)>,
    /// The evaluation under way (not saved: a loaded learner evaluates its pending
    /// point again from the start).
    #[serde(skip)]
    pending: Pending,
    /// The gradient of the last finished evaluation.
    #[serde(skip)]
    grad: Vec<f64>,
    /// The point under evaluation, confined to the box, and which coordinates were
    /// clamped (their gradient is zero).
    #[serde(skip)]
    point: Vec<f64>,
    #[serde(skip)]
    clamped: Vec<bool>,
    #[serde(skip)]
    evidence: Option<EvidenceWorkspace>,
    #[serde(skip)]
    sparse: Option<SparseWorkspace>,
}

impl HyperLearner {
    /// A learner for `gp` minimising `objective`. With `auto_init`, the first
    /// optimisation starts from hyperparameters chosen from its data (for values the
    /// configuration leaves unset).
    pub fn new(
        gp: &SparseOnlineGp,
        objective: LearnObjective,
        options: NcgOptions,
        auto_init: Option<GpConfig>,
    ) -> Self {
        let hp = gp.hyperparameters().clone();
        let cap = gp.capacity() + 1 + gp.settings().window;
        let d = hp.n_in;
        let mut params = vec![0.0; hp.n_params()];
        hp.to_params(&mut params);
        let (evidence, sparse) = Self::workspaces(objective, cap, gp.capacity() + 1, d);
        let np = params.len();
        Self {
            objective,
            jitter: gp.settings().jitter.max(SPARSE_JITTER),
            ncg: Ncg::new(&params, options),
            running: false,
            trial: hp,
            trust: None,
            anchor: params.clone(),
            params,
            data_x: vec![0.0; cap * d],
            data_y: vec![0.0; cap],
            n_data: 0,
            n_bv: 0,
            auto_init,
            runs: 0,
            swaps: 0,
            last: None,
            validate_swap: true,
            restart_growth: 0.0,
            start_points: 0,
            check: Check::Idle,
            check_new: f64::MAX,
            last_check: None,
            pending: Pending::Idle,
            grad: vec![0.0; np],
            point: vec![0.0; np],
            clamped: vec![false; np],
            evidence,
            sparse,
        }
    }

    /// Sets the safeguards against stale results (see [`GpConfig::validate_swap`] and
    /// [`GpConfig::restart_growth`]; `restart_growth = 0` never restarts). A new learner
    /// validates its swaps and never restarts.
    pub fn with_safeguards(mut self, validate_swap: bool, restart_growth: f64) -> Self {
        self.validate_swap = validate_swap;
        self.restart_growth = restart_growth;
        self
    }

    /// Confines online learning to a trust region of half-width `trust` about the
    /// hyperparameters the model starts from ([`GpConfig::hyper_trust`]; `None`: off).
    pub fn with_trust(mut self, trust: Option<f64>) -> Self {
        self.trust = trust;
        self
    }

    /// The trust region's half-width, if one is set ([`GpConfig::hyper_trust`]).
    pub fn trust(&self) -> Option<f64> {
        self.trust
    }

    /// The log-hyperparameters the trust region is centred on (the order of
    /// [`Hyperparameters::to_params`]).
    pub fn anchor(&self) -> &[f64] {
        &self.anchor
    }

    /// The last validated swap decision: the objective of the new and of the
    /// hyperparameters then in use, both on the BVs and window at that time (the new
    /// ones were swapped in if and only if the first is smaller; `f64::MAX` stands for
    /// "not evaluable").
    pub fn last_check(&self) -> Option<(f64, f64)> {
        self.last_check
    }

    fn workspaces(
        objective: LearnObjective,
        n_max: usize,
        m_max: usize,
        d: usize,
    ) -> (Option<EvidenceWorkspace>, Option<SparseWorkspace>) {
        match objective {
            LearnObjective::Exact => (Some(EvidenceWorkspace::new(n_max, d)), None),
            _ => (None, Some(SparseWorkspace::new(n_max, m_max, d))),
        }
    }

    /// The objective in use.
    pub fn objective(&self) -> LearnObjective {
        self.objective
    }

    /// Recreates the workspaces that are not serialised.
    pub(crate) fn restore(&mut self, gp: &SparseOnlineGp) {
        let d = gp.hyperparameters().n_in;
        let np = self.params.len();
        self.grad.resize(np, 0.0);
        self.point.resize(np, 0.0);
        self.clamped.resize(np, false);
        if self.anchor.is_empty() {
            // Saved before trust regions existed: centred on the hyperparameters in use.
            self.anchor.resize(np, 0.0);
            gp.hyperparameters().to_params(&mut self.anchor);
        }
        let cap = self.data_y.len();
        if self.evidence.is_none() && self.sparse.is_none() {
            (self.evidence, self.sparse) =
                Self::workspaces(self.objective, cap, gp.capacity() + 1, d);
        }
    }

    /// Checks a loaded learner of `gp`: buffers sized for its BVs and window, counts
    /// within them, hyperparameters of the same shape, a consistent optimiser state,
    /// every number finite. `path` names it in errors.
    pub(crate) fn validate(&self, path: &str, gp: &SparseOnlineGp) -> Result<()> {
        let f = |field: &str| format!("{path}.{field}");
        let d = gp.hyperparameters().n_in;
        check_hyperparameters(&f("trial"), &self.trial, d)?;
        if self.trial.kind != gp.hyperparameters().kind {
            return Err(invalid_model(
                f("trial.kind"),
                "differs from the model's kernel",
            ));
        }
        let np = self.trial.n_params();
        if self.params.len() != np {
            return Err(invalid_model(
                f("params"),
                format!("has {} values, expected {np}", self.params.len()),
            ));
        }
        self.ncg.validate(&f("ncg"), np)?;
        let cap = gp.capacity() + 1 + gp.settings().window;
        for (field, got, expected) in [
            ("data_x", self.data_x.len(), cap * d),
            ("data_y", self.data_y.len(), cap),
        ] {
            if got != expected {
                return Err(invalid_model(
                    f(field),
                    format!("has {got} values, expected {expected} (BVs + 1 + window)"),
                ));
            }
        }
        if self.n_data > cap || self.n_bv > self.n_data.min(gp.capacity() + 1) {
            return Err(invalid_model(
                f("n_data"),
                format!(
                    "n_data = {} and n_bv = {} do not fit {cap} points",
                    self.n_data, self.n_bv
                ),
            ));
        }
        crate::trust::check_loaded(path, self.trust, &self.anchor, np)?;
        for (field, v) in [
            ("data_x", &self.data_x),
            ("data_y", &self.data_y),
            ("params", &self.params),
        ] {
            if let Some(i) = v.iter().position(|a| !a.is_finite()) {
                return Err(invalid_model(
                    format!("{path}.{field}[{i}]"),
                    "is not finite",
                ));
            }
        }
        if !(self.jitter.is_finite() && self.jitter >= 0.0) {
            return Err(invalid_model(
                f("jitter"),
                format!("{} is not finite and non-negative", self.jitter),
            ));
        }
        if !(self.restart_growth == 0.0
            || self.restart_growth > 1.0 && self.restart_growth.is_finite())
        {
            return Err(invalid_model(
                f("restart_growth"),
                format!("{} is not 0 or a finite value above 1", self.restart_growth),
            ));
        }
        if !self.check_new.is_finite() {
            return Err(invalid_model(f("check_new"), "is not finite"));
        }
        crate::limits::check_counts(
            path,
            &[
                ("runs", self.runs),
                ("swaps", self.swaps),
                ("start_points", self.start_points as u64),
            ],
        )?;
        if let Some(cfg) = &self.auto_init {
            cfg.validate()
                .map_err(|e| invalid_model(f("auto_init"), e.to_string()))?;
        }
        Ok(())
    }

    /// Whether an optimisation (or the validation of its result) is in progress.
    pub fn is_running(&self) -> bool {
        self.running || self.check != Check::Idle
    }

    /// Optimisations completed.
    pub fn runs(&self) -> u64 {
        self.runs
    }

    /// Optimisations whose result was swapped in.
    pub fn swaps(&self) -> u64 {
        self.swaps
    }

    /// The report of the last completed optimisation.
    pub fn last_report(&self) -> Option<&OptimiseReport> {
        self.last.as_ref()
    }

    /// The optimiser (for its progress).
    pub fn ncg(&self) -> &Ncg {
        &self.ncg
    }

    /// Copies the BVs and the window samples that are not BVs into the data buffers.
    fn collect(&mut self, gp: &SparseOnlineGp) -> usize {
        let n = collect_data(gp, &mut self.data_x, &mut self.data_y);
        self.n_data = n;
        self.n_bv = gp.len();
        n
    }

    /// One step with an unlimited budget: starts an optimisation on the current BVs and
    /// window if none is running, else advances it by one whole objective evaluation;
    /// when it finishes, swaps the result into `gp` if the objective improved.
    pub fn step(&mut self, gp: &mut SparseOnlineGp) -> LearnStatus {
        self.step_with_budget(gp, u64::MAX)
    }

    /// One step of about `budget` floating-point operations at most (at least one work
    /// unit; see [`SparseWorkspace::resume`]): as [`HyperLearner::step`], but an
    /// evaluation that does not fit continues in the next step (`Running`).
    pub fn step_with_budget(&mut self, gp: &mut SparseOnlineGp, budget: u64) -> LearnStatus {
        match self.check {
            Check::New => {
                self.evaluate_new(gp, budget);
                return LearnStatus::Running;
            }
            Check::Current => return self.decide(gp, budget),
            Check::Swap => return self.swap(gp, budget),
            Check::Idle => {}
        }
        if self.running && self.restart_growth > 0.0 {
            // BVs plus window (counting window samples that are BVs twice, so no scan
            // is needed; `start_points` is measured the same way), against what they
            // hold when full: once an optimisation started on full memory, no restart.
            let available = gp.len() + gp.window().len();
            let full = gp.capacity() + gp.window().capacity();
            let target = (self.restart_growth * self.start_points as f64).min(full as f64);
            if self.start_points < full && available as f64 >= target {
                self.running = false;
                self.pending = Pending::Idle;
            }
        }
        if !self.running {
            if self.collect(gp) < MIN_POINTS {
                return LearnStatus::NotEnoughData;
            }
            self.start_points = gp.len() + gp.window().len();
            self.trial.assign(gp.hyperparameters());
            // The data-driven start is kept until a run finishes, so that a restarted
            // first run chooses it again from its larger data set.
            if let Some(cfg) = &self.auto_init {
                let (d, n) = (self.trial.n_in, self.n_data);
                let (x, y) = (&self.data_x[..n * d], &self.data_y[..n]);
                initial_hyperparameters_into(cfg, x, y, n, d, &mut self.trial);
            }
            self.trial.to_params(&mut self.params);
            if self.runs == 0 {
                // The trust region is centred on where learning starts.
                self.anchor.copy_from_slice(&self.params);
            }
            self.ncg.reset(&self.params);
            self.running = true;
        }
        let status = match self.advance(budget) {
            None | Some(NcgStatus::Running) => return LearnStatus::Running,
            Some(s) => s,
        };
        self.finish(gp, status)
    }

    /// Ends the running optimisation now and swaps its best point in, as if it had
    /// finished (the explicit call of the issue; with `validate_swap`, only if it is
    /// better on the current data, both evaluations done now). Returns `Kept` if nothing
    /// was running.
    pub fn apply_now(&mut self, gp: &mut SparseOnlineGp) -> LearnStatus {
        if self.check == Check::Idle {
            if !self.running {
                return LearnStatus::Kept;
            }
            self.pending = Pending::Idle;
            let status = self.ncg.status();
            let s = self.finish(gp, status);
            if self.check == Check::Idle {
                return s;
            }
        }
        while self.check == Check::New {
            self.evaluate_new(gp, u64::MAX);
        }
        if self.check == Check::Current {
            self.decide(gp, u64::MAX);
        }
        match self.check {
            Check::Swap => self.swap(gp, u64::MAX),
            _ => LearnStatus::Kept,
        }
    }

    /// Validation, first part: the current BVs and window, and the objective of the new
    /// hyperparameters (`self.trial`) on them (over as many steps as it takes).
    fn evaluate_new(&mut self, gp: &SparseOnlineGp, budget: u64) {
        if self.pending == Pending::Idle {
            self.ensure_workspaces();
            self.collect(gp);
            self.begin_eval(None, Gradients::NONE);
        }
        if let Some(v) = self.continue_eval(budget) {
            self.check_new = finite_or_max(v);
            self.check = Check::Current;
        }
    }

    /// Validation, second part: the objective of the hyperparameters in use on the same
    /// data; in the step that finishes it, the new ones are swapped in if they are
    /// better. `Running` until then.
    fn decide(&mut self, gp: &mut SparseOnlineGp, budget: u64) -> LearnStatus {
        if self.pending == Pending::Idle {
            self.begin_eval(Some(gp.hyperparameters()), Gradients::NONE);
        }
        let Some(current) = self.continue_eval(budget) else {
            return LearnStatus::Running;
        };
        let current = finite_or_max(current);
        let new = self.check_new;
        self.last_check = Some((new, current));
        if new < current {
            self.check = Check::Swap;
            LearnStatus::Running
        } else {
            self.check = Check::Idle;
            LearnStatus::Kept
        }
    }

    /// Swaps the validated hyperparameters in, in resumable units of about `budget`
    /// flops per step ([`SparseOnlineGp::swap_resume`]); `Running` until it is done.
    fn swap(&mut self, gp: &mut SparseOnlineGp, budget: u64) -> LearnStatus {
        match gp.swap_resume(&self.trial, budget) {
            None => LearnStatus::Running,
            Some(swapped) => {
                self.check = Check::Idle;
                if swapped {
                    self.swaps += 1;
                    LearnStatus::Swapped
                } else {
                    LearnStatus::Kept
                }
            }
        }
    }

    /// Starts evaluating the objective at `hp` (`None`: `self.trial`) on the data
    /// buffers; the exact objective is evaluated whole here.
    fn begin_eval(&mut self, hp: Option<&Hyperparameters>, grads: Gradients) {
        self.ensure_workspaces();
        let Self {
            trial,
            sparse,
            evidence,
            data_x,
            data_y,
            n_data,
            n_bv,
            jitter,
            grad,
            objective,
            pending,
            ..
        } = self;
        let hp = hp.unwrap_or(trial);
        *pending = match (objective.sparse(), evidence.as_mut(), sparse.as_mut()) {
            (None, Some(ev), _) => {
                let g = grads.theta.then_some(&mut grad[..]);
                Pending::Done(ev.nlml(hp, data_x, data_y, *n_data, g).unwrap_or(f64::NAN))
            }
            (Some(k), _, Some(sp)) => match sp.begin(k, hp, *n_bv, *n_data, *jitter, grads) {
                Ok(()) => Pending::Sparse,
                Err(_) => Pending::Done(f64::NAN),
            },
            _ => Pending::Done(f64::NAN),
        };
    }

    /// Continues the evaluation under way by at most `budget`; its value (`NaN`: not
    /// evaluable; the gradient asked for is in `self.grad`) when it finishes.
    fn continue_eval(&mut self, budget: u64) -> Option<f64> {
        match self.pending {
            Pending::Idle => Some(f64::NAN),
            Pending::Done(v) => {
                self.pending = Pending::Idle;
                Some(v)
            }
            Pending::Sparse => {
                let d = self.trial.n_in;
                let Some(sp) = self.sparse.as_mut() else {
                    self.pending = Pending::Idle;
                    return Some(f64::NAN);
                };
                let z = &self.data_x[..self.n_bv * d];
                let r = sp.resume(z, &self.data_x, &self.data_y, budget)?;
                self.pending = Pending::Idle;
                let np = self.grad.len();
                self.grad.copy_from_slice(&sp.grad_theta()[..np]);
                Some(r.unwrap_or(f64::NAN))
            }
        }
    }

    /// Creates the workspaces if they are missing (after deserialisation).
    fn ensure_workspaces(&mut self) {
        let d = self.trial.n_in;
        if self.evidence.is_none() && self.sparse.is_none() {
            let m = self.data_y.len() - (self.data_x.len() / d - self.data_y.len());
            (self.evidence, self.sparse) =
                Self::workspaces(self.objective, self.data_y.len(), m, d);
        }
    }

    /// Advances NCG: asks for a point and starts its evaluation if none is under way,
    /// continues the evaluation by at most `budget`, and tells NCG the result when it is
    /// done (`None` until then).
    fn advance(&mut self, budget: u64) -> Option<NcgStatus> {
        if self.pending == Pending::Idle {
            let Some(p) = self.ncg.ask() else {
                return Some(self.ncg.status());
            };
            if !confine(
                p,
                &self.anchor,
                self.trust,
                &mut self.point,
                &mut self.clamped,
            ) {
                self.grad.fill(0.0);
                return Some(self.ncg.tell(f64::NAN, &self.grad));
            }
            self.trial.set_params(&self.point);
            self.begin_eval(None, Gradients::THETA);
        }
        let f = self.continue_eval(budget)?;
        flatten(&mut self.grad, &self.clamped);
        Some(self.ncg.tell(f, &self.grad))
    }

    /// NCG has stopped: records the run and swaps its result in, or, with
    /// `validate_swap`, schedules the validation (the next two steps).
    fn finish(&mut self, gp: &mut SparseOnlineGp, status: NcgStatus) -> LearnStatus {
        self.running = false;
        self.runs += 1;
        self.auto_init = None;
        let improved = self.ncg.best_value() < self.ncg.initial_value();
        self.last = Some(OptimiseReport {
            initial_nlml: finite_or_max(self.ncg.initial_value()),
            final_nlml: finite_or_max(self.ncg.best_value()),
            iterations: self.ncg.iterations(),
            evaluations: self.ncg.evaluations(),
            status,
            points: self.n_data,
        });
        if !self.ncg.best_value().is_finite() {
            return LearnStatus::Kept;
        }
        // The value at the best point is that of its clamped hyperparameters.
        let best = self.ncg.best();
        if !confine(
            best,
            &self.anchor,
            self.trust,
            &mut self.point,
            &mut self.clamped,
        ) {
            return LearnStatus::Kept;
        }
        self.trial.set_params(&self.point);
        if !self.trial.is_finite() {
            return LearnStatus::Kept;
        }
        let changed = self.trial != *gp.hyperparameters();
        if !(improved || changed) {
            return LearnStatus::Kept;
        }
        if self.validate_swap {
            self.check = Check::New;
            return LearnStatus::Running;
        }
        if gp.swap_hyperparameters(&self.trial) {
            self.swaps += 1;
            LearnStatus::Swapped
        } else {
            LearnStatus::Kept
        }
    }
}

/// The point to evaluate for NCG's `p`, into `point` (`clamped`: the coordinates
/// moved); `false` if `p` cannot be evaluated. Without a trust region a point outside
/// `|theta| <= MAX_LOG` is refused (NCG backs off); with one it is clamped onto the
/// region's box (`crate::trust`).
fn confine(
    p: &[f64],
    anchor: &[f64],
    trust: Option<f64>,
    point: &mut [f64],
    clamped: &mut [bool],
) -> bool {
    if !p.iter().all(|v| v.is_finite())
        || trust.is_none() && p.iter().any(|v| !at_most(v.abs(), MAX_LOG))
    {
        return false;
    }
    clamp_into(p, anchor, trust, point, clamped);
    true
}
