//! Online hyperparameter learning for a SOGP (thesis 5.3; `ALGORITHMS.md` section 3).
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
//! Log-hyperparameters are confined to `|theta| <= 15` (outside, the objective reports
//! "not evaluable" and NCG backs off). Everything is preallocated: steps do not allocate.

use serde::{Deserialize, Serialize};

use crate::config::GpConfig;
use crate::evidence::EvidenceWorkspace;
use crate::init::initial_hyperparameters;
use crate::kernel::Hyperparameters;
use crate::ncg::{Ncg, NcgOptions, NcgStatus};
use crate::online::SparseOnlineGp;
use crate::rebuild::collect_data;
use crate::sparse_evidence::{SparseObjective, SparseWorkspace};
use crate::stats::OptimiseReport;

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

/// What a learning step did.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum LearnStatus {
    /// Fewer than 8 distinct samples: nothing to learn from yet.
    NotEnoughData,
    /// An optimisation is in progress (one evaluation done).
    Running,
    /// An optimisation finished and its hyperparameters were swapped in.
    Swapped,
    /// An optimisation finished without improving the evidence (or the rebuild failed):
    /// the hyperparameters stay.
    Kept,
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
            evidence,
            sparse,
        }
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

    /// Whether an optimisation is in progress.
    pub fn is_running(&self) -> bool {
        self.running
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
        if !self.running {
            if self.collect(gp) < MIN_POINTS {
                return LearnStatus::NotEnoughData;
            }
            self.trial.assign(gp.hyperparameters());
            if let Some(cfg) = self.auto_init.take() {
                let d = self.trial.n_in;
                let n = self.n_data;
                if let Ok(hp) =
                    initial_hyperparameters(&cfg, &self.data_x[..n * d], &self.data_y[..n], n, d)
                {
                    self.trial = hp;
                }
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
    /// finished (the explicit call of the issue). Returns `Kept` if nothing was running.
    pub fn apply_now(&mut self, gp: &mut SparseOnlineGp) -> LearnStatus {
        if !self.running {
            return LearnStatus::Kept;
        }
        let status = self.ncg.status();
        self.finish(gp, status)
    }

    fn advance(&mut self) -> NcgStatus {
        let d = self.trial.n_in;
        if self.evidence.is_none() && self.sparse.is_none() {
            let m = self.data_y.len() - (self.data_x.len() / d - self.data_y.len());
            (self.evidence, self.sparse) =
                Self::workspaces(self.objective, self.data_y.len(), m, d);
        }
        let trial = &mut self.trial;
        let (x, y, n, nz) = (&self.data_x, &self.data_y, self.n_data, self.n_bv);
        let jitter = self.jitter;
        let kind = self.objective.sparse();
        let (evidence, sparse) = (&mut self.evidence, &mut self.sparse);
        let mut objective = |p: &[f64], g: &mut [f64]| {
            if p.iter().any(|v| v.abs() > MAX_LOG) {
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

    fn finish(&mut self, gp: &mut SparseOnlineGp, status: NcgStatus) -> LearnStatus {
        self.running = false;
        self.runs += 1;
        let improved = self.ncg.best_value() < self.ncg.initial_value();
        self.last = Some(OptimiseReport {
            initial_nlml: self.ncg.initial_value(),
            final_nlml: self.ncg.best_value(),
            iterations: self.ncg.iterations(),
            evaluations: self.ncg.evaluations(),
            status,
            points: self.n_data,
        });
        if !self.ncg.best_value().is_finite() {
            return LearnStatus::Kept;
        }
        self.trial.set_params(self.ncg.best());
        let changed = self.trial != *gp.hyperparameters();
        if !(improved || changed) {
            return LearnStatus::Kept;
        }
        if gp.swap_hyperparameters(&self.trial) {
            self.swaps += 1;
            LearnStatus::Swapped
        } else {
            LearnStatus::Kept
        }
    }
}
