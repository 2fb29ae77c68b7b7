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
//!   and window, the data the rebuilt posterior will be computed from (one evaluation per
//!   step, two extra steps), and the new ones are swapped in only if they are better
//!   there. The comparison NCG itself makes is against its own start point on its own
//!   (old) snapshot, which says nothing about the data the model has now.
//!
//! Log-hyperparameters are confined to `|theta| <= 15` (outside, the objective reports
//! "not evaluable" and NCG backs off). Everything is preallocated: steps do not allocate.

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
use crate::sparse_evidence::{SparseObjective, SparseWorkspace};
use crate::stats::{OptimiseReport, finite_or_max};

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

/// Largest magnitude of a log-hyperparameter the learner explores.
const MAX_LOG: f64 = 15.0;
/// Smallest data set worth optimising on.
const MIN_POINTS: usize = 8;

fn default_true() -> bool {
    true
}

/// The objective (without gradient) of `hp` on the first `n` points of `x`, `y`, the
/// first `nz` of which are the inducing inputs; `f64::MAX` if it cannot be evaluated
/// (finite, so that the learner state stays serialisable as JSON).
#[allow(clippy::too_many_arguments)]
fn objective_value(
    kind: Option<SparseObjective>,
    evidence: Option<&mut EvidenceWorkspace>,
    sparse: Option<&mut SparseWorkspace>,
    hp: &Hyperparameters,
    x: &[f64],
    y: &[f64],
    n: usize,
    nz: usize,
    jitter: f64,
) -> f64 {
    let d = hp.n_in;
    let r = match (kind, evidence, sparse) {
        (None, Some(ev), _) => ev.nlml(hp, x, y, n, None),
        (Some(k), _, Some(sp)) => sp.nlml(k, hp, &x[..nz * d], nz, x, y, n, jitter, None, None),
        _ => return f64::MAX,
    };
    match r {
        Ok(v) if v.is_finite() => v,
        _ => f64::MAX,
    }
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
        Self {
            objective,
            jitter: gp.settings().jitter.max(SPARSE_JITTER),
            ncg: Ncg::new(&params, options),
            running: false,
            trial: hp,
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

    /// One step: starts an optimisation on the current BVs and window if none is
    /// running, else advances it by one evidence evaluation; when it finishes, swaps
    /// the result into `gp` if the evidence improved.
    pub fn step(&mut self, gp: &mut SparseOnlineGp) -> LearnStatus {
        match self.check {
            Check::New => {
                self.evaluate_new(gp);
                return LearnStatus::Running;
            }
            Check::Current => return self.decide(gp),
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
            self.ncg.reset(&self.params);
            self.running = true;
        }
        let status = self.advance();
        if status == NcgStatus::Running {
            return LearnStatus::Running;
        }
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
            let status = self.ncg.status();
            let s = self.finish(gp, status);
            if self.check == Check::Idle {
                return s;
            }
        }
        if self.check == Check::New {
            self.evaluate_new(gp);
        }
        self.decide(gp)
    }

    /// Validation, first step: the current BVs and window, and the objective of the new
    /// hyperparameters (`self.trial`) on them.
    fn evaluate_new(&mut self, gp: &SparseOnlineGp) {
        self.ensure_workspaces();
        let n = self.collect(gp);
        self.check_new = objective_value(
            self.objective.sparse(),
            self.evidence.as_mut(),
            self.sparse.as_mut(),
            &self.trial,
            &self.data_x,
            &self.data_y,
            n,
            self.n_bv,
            self.jitter,
        );
        self.check = Check::Current;
    }

    /// Validation, second step: the objective of the hyperparameters in use on the same
    /// data; swaps the new ones in if they are better.
    fn decide(&mut self, gp: &mut SparseOnlineGp) -> LearnStatus {
        self.check = Check::Idle;
        self.ensure_workspaces();
        let current = objective_value(
            self.objective.sparse(),
            self.evidence.as_mut(),
            self.sparse.as_mut(),
            gp.hyperparameters(),
            &self.data_x,
            &self.data_y,
            self.n_data,
            self.n_bv,
            self.jitter,
        );
        let new = self.check_new;
        self.last_check = Some((new, current));
        let better = new < current;
        if better && gp.swap_hyperparameters(&self.trial) {
            self.swaps += 1;
            LearnStatus::Swapped
        } else {
            LearnStatus::Kept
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

    fn advance(&mut self) -> NcgStatus {
        let d = self.trial.n_in;
        self.ensure_workspaces();
        let trial = &mut self.trial;
        let (x, y, n, nz) = (&self.data_x, &self.data_y, self.n_data, self.n_bv);
        let jitter = self.jitter;
        let kind = self.objective.sparse();
        let (evidence, sparse) = (&mut self.evidence, &mut self.sparse);
        let mut objective = |p: &[f64], g: &mut [f64]| {
            if p.iter().any(|v| !at_most(v.abs(), MAX_LOG)) {
                return f64::NAN;
            }
            trial.set_params(p);
            let r = match (kind, evidence.as_mut(), sparse.as_mut()) {
                (None, Some(ev), _) => ev.nlml(trial, x, y, n, Some(g)),
                (Some(k), _, Some(sp)) => {
                    sp.nlml(k, trial, &x[..nz * d], nz, x, y, n, jitter, Some(g), None)
                }
                _ => return f64::NAN,
            };
            r.unwrap_or(f64::NAN)
        };
        self.ncg.step(&mut objective)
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
        self.trial.set_params(self.ncg.best());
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
