//! The sparse online GP for `n_out` outputs (one [`SparseOnlineGp`] per output, e.g. per
//! joint, each with its own hyperparameters, as the thesis tunes them per joint), with
//! normalisation, a prior mean function ([`MultiOutput`]) and online hyperparameter
//! learning.

use nalgebra::DMatrix;
use serde::{Deserialize, Serialize};

use crate::config::GpConfig;
use crate::error::{GpError, Result, invalid_model};
use crate::frontend::Frontend;
use crate::hyperlearn::{HyperLearner, LearnObjective, LearnStatus};
use crate::init::{initial_hyperparameters, needs_data};
use crate::kernel::Hyperparameters;
use crate::limits::{Model, check_memory};
use crate::multi::{MultiOutput, OutputGp, round_robin};
use crate::online::{SogpCounters, SogpSettings, SparseOnlineGp};
use crate::sparse_evidence::SparseObjective;
use crate::stats::{FitReport, OptimiseReport};

/// Default number of basis vectors (thesis 5.3.1: 35).
pub const DEFAULT_CAPACITY: usize = 35;
/// Default window of recent samples for online learning.
pub const DEFAULT_WINDOW: usize = 100;
/// Default jitter for rebuilding `Q`.
pub const DEFAULT_JITTER: f64 = 1e-8;

/// Statistics of one output of a [`Sogp`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SogpOutputStats {
    /// Basis vectors in use.
    pub basis_vectors: usize,
    /// Capacity `M`.
    pub capacity: usize,
    /// Update counters.
    pub counters: SogpCounters,
    /// Completed hyperparameter optimisations.
    pub learning_runs: u64,
    /// Whether an optimisation is in progress.
    pub learning: bool,
    /// Hyperparameters in use (normalised units).
    pub hyperparameters: Hyperparameters,
}

/// Statistics of a [`Sogp`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SogpStats {
    /// Per output.
    pub outputs: Vec<SogpOutputStats>,
    /// Samples refused by the outlier gate ([`GpConfig::outlier_gate`]).
    #[serde(default)]
    pub outliers: u64,
}

/// Sparse online GP regression with `n_out` outputs: `M` basis vectors per output fixed
/// at construction, hyperparameters learned online ([`Sogp::learn_step`]).
///
/// ```
/// use invdyn_sogp::{GpConfig, Sogp};
///
/// let cfg = GpConfig { capacity: Some(20), lengthscales: Some(vec![0.5]),
///                      signal_variance: Some(1.0), noise_variance: Some(0.01),
///                      optimise: false, ..GpConfig::default() };
/// let mut gp = Sogp::new(cfg, 1, 1)?;
/// for i in 0..200 {
///     let x = (i % 50) as f64 / 10.0;
///     gp.update(&[x], &[x.sin()])?;
/// }
/// let (mut mean, mut var) = ([0.0], [0.0]);
/// gp.predict(&[2.05], &mut mean, &mut var)?;
/// assert!((mean[0] - 2.05f64.sin()).abs() < 0.05 && var[0] >= 0.0);
/// assert!(gp.update(&[f64::NAN], &[0.0]).is_err()); // rejected, model unchanged
/// # Ok::<(), invdyn_sogp::GpError>(())
/// ```
pub type Sogp = MultiOutput<SparseOnlineGp>;

/// What a [`Sogp`] holds besides its outputs: the hyperparameter learners.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct SogpShared {
    learners: Vec<HyperLearner>,
    next_learner: usize,
}

/// Where output `j` of `n_out` starts its count towards the periodic rebuild of `Q`
/// ([`GpConfig::rebuild_every`]): spread over the period, so that the outputs (updated
/// together, one sample each) do not all rebuild, `O(M^3)` each, in the same update.
fn rebuild_phase(settings: &SogpSettings, j: usize, n_out: usize) -> usize {
    settings.rebuild_every * j / n_out.max(1)
}

fn settings(config: &GpConfig) -> SogpSettings {
    SogpSettings {
        capacity: config.capacity.unwrap_or(DEFAULT_CAPACITY),
        novelty: config.novelty,
        eta_scaling: config.eta_scaling,
        rebuild_every: config.rebuild_every,
        jitter: config.jitter.unwrap_or(DEFAULT_JITTER),
        window: config.window.unwrap_or(DEFAULT_WINDOW),
    }
}

/// The learner of `gp` (`auto`: the configuration its first run restarts the
/// hyperparameters from the data with, when they are not all given).
fn learner(config: &GpConfig, gp: &SparseOnlineGp, auto: Option<GpConfig>) -> HyperLearner {
    HyperLearner::new(gp, config.learn_objective, config.ncg_options(), auto)
        .with_safeguards(config.validate_swap, config.restart_growth)
        .with_trust(config.hyper_trust)
}

impl OutputGp for SparseOnlineGp {
    type Shared = SogpShared;
    type Saved = Self;

    fn fresh(config: &GpConfig, hp: Hyperparameters, j: usize, n_out: usize) -> Self {
        let settings = settings(config);
        let phase = rebuild_phase(&settings, j, n_out);
        let mut gp = SparseOnlineGp::new(hp, settings);
        gp.since_rebuild = phase;
        gp
    }

    fn fresh_shared(config: &GpConfig, outputs: &[Self]) -> SogpShared {
        let auto = needs_data(config).then(|| config.clone());
        let learners = if config.optimise {
            outputs
                .iter()
                .map(|gp| learner(config, gp, auto.clone()))
                .collect()
        } else {
            Vec::new()
        };
        SogpShared {
            learners,
            next_learner: 0,
        }
    }

    fn check_memory(config: &GpConfig, n_in: usize, n_out: usize) -> Result<()> {
        check_memory(
            Model::Sogp,
            config,
            config.capacity.unwrap_or(DEFAULT_CAPACITY),
            config.window.unwrap_or(DEFAULT_WINDOW),
            n_in,
            n_out,
            (DEFAULT_CAPACITY, DEFAULT_WINDOW),
        )
    }

    fn hyperparameters(&self) -> &Hyperparameters {
        SparseOnlineGp::hyperparameters(self)
    }

    fn predict_mean(&self, x: &[f64]) -> f64 {
        SparseOnlineGp::predict_mean(self, x)
    }

    fn predict(&self, x: &[f64]) -> (f64, f64) {
        SparseOnlineGp::predict(self, x)
    }

    /// The gate scores the planned step: its moments come after any recovery rebuild.
    const GATE_AFTER_PREPARE: bool = true;

    fn gate_moments(&self, _x: &[f64]) -> (f64, f64) {
        (self.plan.mu, self.plan.var)
    }

    fn prepare(&mut self, output: usize, x: &[f64], r: f64) -> Result<()> {
        SparseOnlineGp::prepare(self, x, r, None)
            .map_err(|field| GpError::NonFiniteUpdate { output, field })
    }

    /// Cannot fail: [`OutputGp::prepare`] checked everything.
    fn commit(&mut self, _output: usize, x: &[f64], r: f64) -> Result<()> {
        SparseOnlineGp::commit(self, x, r);
        Ok(())
    }

    /// Never needed: no commit fails.
    fn rollback(&mut self) {}

    fn build(_: &GpConfig, _: &Frontend, saved: Vec<Self>) -> Result<Vec<Self>> {
        Ok(saved)
    }

    fn validate(m: &Sogp, _built: bool) -> Result<()> {
        let cfg = &m.config;
        let (n_in, n_out) = (m.front.n_in, m.front.n_out);
        let shared = &m.shared;
        <Self as OutputGp>::check_memory(cfg, n_in, n_out)
            .map_err(|e| invalid_model("config", e.to_string()))?;
        m.front.validate_against(cfg, m.outputs.len())?;
        let settings = settings(cfg);
        for (j, gp) in m.outputs.iter().enumerate() {
            if gp.settings != settings {
                return Err(invalid_model(
                    format!("outputs[{j}].settings"),
                    "do not match the configuration",
                ));
            }
            gp.validate(&format!("outputs[{j}]"), n_in)?;
        }
        let expected = if cfg.optimise { n_out } else { 0 };
        if shared.learners.len() != expected {
            return Err(invalid_model(
                "learners",
                format!(
                    "has {} learners, expected {expected} (optimise = {})",
                    shared.learners.len(),
                    cfg.optimise
                ),
            ));
        }
        for (j, (l, gp)) in shared.learners.iter().zip(&m.outputs).enumerate() {
            if l.objective() != cfg.learn_objective {
                return Err(invalid_model(
                    format!("learners[{j}].objective"),
                    "does not match learn_objective of the configuration",
                ));
            }
            l.validate(&format!("learners[{j}]"), gp)?;
        }
        if shared.next_learner >= shared.learners.len().max(1) {
            return Err(invalid_model(
                "next_learner",
                format!("{} is not an output", shared.next_learner),
            ));
        }
        Ok(())
    }

    fn restore(outputs: &mut [Self], shared: &mut SogpShared) {
        for gp in outputs.iter_mut() {
            gp.restore();
        }
        for (l, gp) in shared.learners.iter_mut().zip(outputs.iter()) {
            l.restore(gp);
        }
    }
}

impl MultiOutput<SparseOnlineGp> {
    /// The hyperparameter learner of output `j` (`None` if `optimise = false`).
    pub fn learner(&self, j: usize) -> Option<&HyperLearner> {
        self.shared.learners.get(j)
    }

    /// One bounded step of online hyperparameter learning: advances the optimisation of
    /// one output (round robin) by about [`GpConfig::learn_step_flops`] floating-point
    /// operations of objective evaluation on its BVs and window (one evaluation costs
    /// `O((M + W) (M^2 + M D))` and spans several steps), swapping the result in when it
    /// finishes (with [`GpConfig::validate_swap`], after the validation evaluations and
    /// only if it is better than the hyperparameters in use on the current BVs and
    /// window). Allocation-free.
    /// Returns `None` if learning is off (`optimise = false`).
    pub fn learn_step(&mut self) -> Option<(usize, LearnStatus)> {
        let shared = &mut self.shared;
        let j = round_robin(&mut shared.next_learner, shared.learners.len())?;
        let budget = self.config.step_budget();
        Some((
            j,
            shared.learners[j].step_with_budget(&mut self.outputs[j], budget),
        ))
    }

    /// Ends every running optimisation now and swaps in the best hyperparameters found
    /// so far (instead of waiting for them to finish).
    pub fn apply_learned_now(&mut self) {
        for (l, gp) in self.shared.learners.iter_mut().zip(&mut self.outputs) {
            l.apply_now(gp);
        }
    }

    /// Thesis 5.3's initialisation: optimises each output's initial hyperparameters
    /// offline on a batch (rows are samples; e.g. recorded motor babbling), with the
    /// objective online learning uses (`learn_objective`) on a random subset of the
    /// batch, and starts the model from them. The model learns
    /// nothing else from the batch. Only for a model that has learned nothing yet; rows
    /// are checked as in [`Sogp::fit`]. Returns one report per output.
    pub fn initialise_hyperparameters(
        &mut self,
        x: &DMatrix<f64>,
        y: &DMatrix<f64>,
    ) -> Result<Vec<OptimiseReport>> {
        let objective = match self.config.learn_objective {
            LearnObjective::Fitc => SparseObjective::Fitc,
            LearnObjective::Dtc => SparseObjective::Dtc,
            LearnObjective::Vfe | LearnObjective::Exact => SparseObjective::Vfe,
        };
        let fresh = self.outputs.iter().all(|g| g.counters().updates == 0);
        self.pretrain(fresh, objective, x, y, Self::restart_output)
    }

    /// Output `j` starts again, empty, from `hp` (and so does its learner).
    fn restart_output(&mut self, j: usize, hp: Hyperparameters) {
        self.outputs[j] = OutputGp::fresh(&self.config, hp, j, self.outputs.len());
        if self.config.optimise {
            self.shared.learners[j] = learner(&self.config, &self.outputs[j], None);
        }
    }

    /// Streams a batch (rows are samples) through [`Sogp::update`], taking one learning
    /// step per output every `learn_every` samples when `optimise`. If the model has
    /// seen no data yet, hyperparameters missing from the configuration are first chosen
    /// from the whole batch. Bad rows (non-finite or too large values, wrong shapes) are
    /// rejected before anything is learned, with an error naming the row. A row whose
    /// update would overflow is skipped, as `update` would refuse it, and counted in
    /// [`FitReport::refused`]; the outlier gate does not apply.
    pub fn fit(&mut self, x: &DMatrix<f64>, y: &DMatrix<f64>) -> Result<FitReport> {
        let (xs, res) = self.front.batch(x, y)?;
        let n = x.nrows();
        let d = self.front.n_in;
        let fresh = self.outputs.iter().all(|g| g.counters().updates == 0);
        if fresh && needs_data(&self.config) {
            for (j, r) in res.iter().enumerate() {
                let hp = initial_hyperparameters(&self.config, &xs, r, n, d)?;
                self.restart_output(j, hp);
            }
        }
        let every = self.config.learn_every.max(1);
        let mut refused = 0;
        for i in 0..n {
            let xi = &xs[i * d..(i + 1) * d];
            let ok = self
                .outputs
                .iter_mut()
                .enumerate()
                .all(|(j, gp)| gp.prepare(xi, res[j][i], None).is_ok());
            if ok {
                for (j, gp) in self.outputs.iter_mut().enumerate() {
                    gp.commit(xi, res[j][i]);
                }
            } else {
                refused += 1;
            }
            if (i + 1) % every == 0 {
                for (l, gp) in self.shared.learners.iter_mut().zip(&mut self.outputs) {
                    l.step(gp);
                }
            }
        }
        Ok(FitReport {
            samples: n,
            refused,
            optimisations: (0..self.front.n_out)
                .map(|j| self.learner(j).and_then(|l| l.last_report().cloned()))
                .collect(),
        })
    }

    /// Statistics.
    pub fn stats(&self) -> SogpStats {
        SogpStats {
            outputs: self
                .outputs
                .iter()
                .enumerate()
                .map(|(j, gp)| SogpOutputStats {
                    basis_vectors: gp.len(),
                    capacity: gp.capacity(),
                    counters: gp.counters().clone(),
                    learning_runs: self.learner(j).map_or(0, |l| l.runs()),
                    learning: self.learner(j).is_some_and(|l| l.is_running()),
                    hyperparameters: gp.hyperparameters().clone(),
                })
                .collect(),
            outliers: self.outliers,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn saving_refuses_a_non_finite_number_naming_the_field() {
        let cfg = GpConfig {
            capacity: Some(4),
            ..GpConfig::default()
        };
        let mut m = Sogp::new(cfg, 2, 2).unwrap();
        m.update(&[0.1, 0.2], &[1.0, 2.0]).unwrap();
        assert!(m.to_json().is_ok());
        // serde_json would write these as `null`, which `load` refuses.
        for (j, v) in [(0, f64::NAN), (1, f64::INFINITY)] {
            let mut bad = m.clone();
            bad.outputs[j].alpha[0] = v;
            match bad.to_json() {
                Err(GpError::InvalidModel { field, .. }) => {
                    assert_eq!(field, format!("outputs[{j}].alpha[0]"));
                }
                other => panic!("{other:?}"),
            }
            let path = std::env::temp_dir().join(format!("sogp-nan-{}-{j}", std::process::id()));
            assert!(bad.save(&path).is_err());
            assert!(!path.exists(), "nothing is written");
        }
    }
}
