//! The sparse online GP for `n_out` outputs (one [`SparseOnlineGp`] per output, e.g. per
//! joint, each with its own hyperparameters, as the thesis tunes them per joint), with
//! normalisation, a prior mean function and online hyperparameter learning.

use std::path::Path;

use nalgebra::DMatrix;
use serde::{Deserialize, Serialize};

use crate::config::GpConfig;
use crate::error::{GpError, Result, at_most, invalid_model};
use crate::frontend::Frontend;
use crate::hyperlearn::{HyperLearner, LearnObjective, LearnStatus};
use crate::init::{initial_hyperparameters, needs_data};
use crate::kernel::Hyperparameters;
use crate::limits::{Model, check_memory};
use crate::online::{SogpCounters, SogpSettings, SparseOnlineGp};
use crate::persist;
use crate::pretrain::optimise_initial;
use crate::prior::SharedPrior;
use crate::scratch::Scratch;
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

pub(crate) fn is_zero(v: &u64) -> bool {
    *v == 0
}

/// Sparse online GP regression with `n_out` outputs.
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
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Sogp {
    config: GpConfig,
    front: Frontend,
    outputs: Vec<SparseOnlineGp>,
    learners: Vec<HyperLearner>,
    next_learner: usize,
    /// Samples refused by the outlier gate.
    #[serde(default, skip_serializing_if = "is_zero")]
    outliers: u64,
    #[serde(skip)]
    scratch: Scratch,
}

/// Where output `j` of `n_out` starts its count towards the periodic rebuild of `Q`
/// ([`GpConfig::rebuild_every`]): spread over the period, so that the outputs (updated
/// together, one sample each) do not all rebuild, `O(M^3)` each, in the same update.
fn rebuild_phase(settings: &SogpSettings, j: usize, n_out: usize) -> usize {
    settings.rebuild_every * j / n_out.max(1)
}

impl Sogp {
    /// A model with no data for `n_in` inputs and `n_out` outputs. Hyperparameters not
    /// given in `config` start at `l = 1`, `sf^2 = 1`, `sn^2 = 0.1` (normalised units) and,
    /// with `optimise`, the first online optimisation restarts them from its data.
    ///
    /// The configuration is validated whole first ([`GpConfig::validate`]), and the
    /// sizes (`n_in`, `n_out`, `capacity`, `window`) against [`crate::limits`], including
    /// the memory budget [`MAX_MODEL_BYTES`](crate::limits::MAX_MODEL_BYTES) for all
    /// buffers, before anything is allocated.
    pub fn new(config: GpConfig, n_in: usize, n_out: usize) -> Result<Self> {
        let front = Frontend::new(&config, n_in, n_out)?;
        Self::check_memory(&config, n_in, n_out)?;
        let hp = initial_hyperparameters(&config, &[], &[], 0, n_in)?;
        let settings = Self::settings(&config);
        let outputs: Vec<SparseOnlineGp> = (0..n_out)
            .enumerate()
            .map(|(j, _)| {
                let mut gp = SparseOnlineGp::new(hp.clone(), settings.clone());
                gp.since_rebuild = rebuild_phase(&settings, j, n_out);
                gp
            })
            .collect();
        let auto = needs_data(&config).then(|| config.clone());
        let learners = if config.optimise {
            outputs
                .iter()
                .map(|gp| {
                    HyperLearner::new(
                        gp,
                        config.learn_objective,
                        config.ncg_options(),
                        auto.clone(),
                    )
                    .with_safeguards(config.validate_swap, config.restart_growth)
                })
                .collect()
        } else {
            Vec::new()
        };
        Ok(Self {
            scratch: Scratch::new(n_in + n_out),
            config,
            front,
            outputs,
            learners,
            next_learner: 0,
            outliers: 0,
        })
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

    /// Attaches (or removes) the prior mean function.
    pub fn set_prior(&mut self, prior: Option<SharedPrior>) {
        self.front.prior = prior;
    }

    /// Builder form of [`Sogp::set_prior`].
    pub fn with_prior(mut self, prior: SharedPrior) -> Self {
        self.set_prior(Some(prior));
        self
    }

    /// The configuration.
    pub fn config(&self) -> &GpConfig {
        &self.config
    }

    /// Input dimension.
    pub fn n_in(&self) -> usize {
        self.front.n_in
    }

    /// Output dimension.
    pub fn n_out(&self) -> usize {
        self.front.n_out
    }

    /// The GP of output `j`.
    pub fn output(&self, j: usize) -> &SparseOnlineGp {
        &self.outputs[j]
    }

    /// The hyperparameter learner of output `j` (`None` if `optimise = false`).
    pub fn learner(&self, j: usize) -> Option<&HyperLearner> {
        self.learners.get(j)
    }

    /// Learns from one sample with the attached prior (zero without one):
    /// `O(M^2 + M D)` per output, allocation-free (also when it refuses).
    ///
    /// The update is transactional: the model is unchanged (bit for bit) when it returns
    /// an error, which it does for
    /// - wrong lengths ([`GpError::WrongLength`]) and NaN or infinite values, also in the
    ///   prior's output ([`GpError::NonFinite`]);
    /// - finite values too large to learn safely ([`GpError::TooLarge`]): `|x_d|`,
    ///   `|x_d / norm_in_d|`, `|y_j|` or `|(y_j - m_j(x)) / norm_out_j|` above
    ///   [`MAX_MAGNITUDE`](crate::limits::MAX_MAGNITUDE);
    /// - a sample that would make `alpha`, `C` or `Q` of any output non-finite or larger
    ///   than [`MAX_STATE`](crate::limits::MAX_STATE) ([`GpError::NonFiniteUpdate`]):
    ///   every output's step (and deletion) is planned and checked in `O(M)` before any
    ///   output is changed;
    /// - with [`GpConfig::outlier_gate`], an outlier ([`GpError::Outlier`]; counted in
    ///   [`SogpStats::outliers`]).
    ///
    /// (A posterior found broken by round-off at `x`, with a negative predictive
    /// variance, is still rebuilt from the BVs and window first, as before.)
    pub fn update(&mut self, x: &[f64], y: &[f64]) -> Result<()> {
        self.update_inner(x, y, None)
    }

    /// As [`Sogp::update`] with the prior mean `m(x)` given by the caller.
    pub fn update_with_prior(&mut self, x: &[f64], y: &[f64], prior: &[f64]) -> Result<()> {
        self.update_inner(x, y, Some(prior))
    }

    fn update_inner(&mut self, x: &[f64], y: &[f64], prior: Option<&[f64]>) -> Result<()> {
        let (n_in, n_out) = (self.front.n_in, self.front.n_out);
        let buf = self.scratch.get_mut(n_in + n_out);
        let (xs, r) = buf.split_at_mut(n_in);
        self.front.residuals(x, y, prior, xs, r)?;
        for (output, (gp, &rj)) in self.outputs.iter_mut().zip(r.iter()).enumerate() {
            gp.prepare(xs, rj, None)
                .map_err(|field| GpError::NonFiniteUpdate { output, field })?;
        }
        if let Some(limit) = self.config.outlier_gate {
            let mut worst: Option<(usize, f64)> = None;
            for (j, (gp, &rj)) in self.outputs.iter().zip(r.iter()).enumerate() {
                let sn2 = gp.hyperparameters().noise_variance();
                let score = (rj - gp.plan.mu).abs() / (gp.plan.var + sn2).sqrt();
                if !at_most(score, limit) && worst.is_none_or(|(_, w)| score > w) {
                    worst = Some((j, score));
                }
            }
            if let Some((output, score)) = worst {
                self.outliers += 1;
                return Err(GpError::Outlier {
                    output,
                    score,
                    limit,
                });
            }
        }
        for (gp, &rj) in self.outputs.iter_mut().zip(r.iter()) {
            gp.commit(xs, rj);
        }
        Ok(())
    }

    /// Predictive mean `m(x) + k^T alpha` and latent variance (never negative) of every
    /// output, `O(M^2 + M D)` per output, allocation-free. Add
    /// [`Sogp::noise_variance`] for the variance of a new observation. A result that
    /// would not be finite is an error ([`GpError::NonFiniteResult`]).
    pub fn predict(&self, x: &[f64], mean_out: &mut [f64], var_out: &mut [f64]) -> Result<()> {
        self.predict_inner(x, None, mean_out, Some(var_out))
    }

    /// Predictive mean only, `O(M D)` per output.
    pub fn predict_mean(&self, x: &[f64], mean_out: &mut [f64]) -> Result<()> {
        self.predict_inner(x, None, mean_out, None)
    }

    /// As [`Sogp::predict`] with the prior mean `m(x)` given by the caller.
    pub fn predict_with_prior(
        &self,
        x: &[f64],
        prior: &[f64],
        mean_out: &mut [f64],
        var_out: Option<&mut [f64]>,
    ) -> Result<()> {
        self.predict_inner(x, Some(prior), mean_out, var_out)
    }

    fn predict_inner(
        &self,
        x: &[f64],
        prior: Option<&[f64]>,
        mean_out: &mut [f64],
        mut var_out: Option<&mut [f64]>,
    ) -> Result<()> {
        self.front.check_outputs(mean_out, var_out.as_deref())?;
        self.scratch.with(self.front.n_in, |xs| -> Result<()> {
            self.front.input(x, xs)?;
            self.front.prior_mean(x, prior, mean_out)?;
            for (j, gp) in self.outputs.iter().enumerate() {
                let s = self.front.norm.norm_out[j];
                match var_out.as_deref_mut() {
                    Some(v) => {
                        let (mu, var) = gp.predict(xs);
                        mean_out[j] += s * mu;
                        v[j] = s * s * var;
                    }
                    None => mean_out[j] += s * gp.predict_mean(xs),
                }
            }
            Ok(())
        })?;
        self.front.check_results(mean_out, var_out.as_deref())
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
        if self.learners.is_empty() {
            return None;
        }
        let j = self.next_learner % self.learners.len();
        self.next_learner = (j + 1) % self.learners.len();
        let budget = self.config.step_budget();
        Some((
            j,
            self.learners[j].step_with_budget(&mut self.outputs[j], budget),
        ))
    }

    /// Ends every running optimisation now and swaps in the best hyperparameters found
    /// so far (instead of waiting for them to finish).
    pub fn apply_learned_now(&mut self) {
        for (l, gp) in self.learners.iter_mut().zip(&mut self.outputs) {
            l.apply_now(gp);
        }
    }

    /// Thesis 5.3's initialisation: optimises each output's initial hyperparameters
    /// offline on a batch (rows are samples; e.g. recorded motor babbling), with the
    /// objective online learning uses (`learn_objective`) on a random subset of the
    /// batch (see [`crate::pretrain`]), and starts the model from them. The model learns
    /// nothing else from the batch. Only for a model that has learned nothing yet; rows
    /// are checked as in [`Sogp::fit`]. Returns one report per output.
    pub fn initialise_hyperparameters(
        &mut self,
        x: &DMatrix<f64>,
        y: &DMatrix<f64>,
    ) -> Result<Vec<OptimiseReport>> {
        if self.outputs.iter().any(|g| g.counters().updates > 0) {
            return Err(GpError::InvalidData(
                "initial hyperparameters can only be set before the model learns".into(),
            ));
        }
        let (xs, res) = self.front.batch(x, y)?;
        let (n, d) = (x.nrows(), self.front.n_in);
        let objective = match self.config.learn_objective {
            LearnObjective::Fitc => SparseObjective::Fitc,
            LearnObjective::Dtc => SparseObjective::Dtc,
            LearnObjective::Vfe | LearnObjective::Exact => SparseObjective::Vfe,
        };
        let mut found = Vec::with_capacity(res.len());
        for r in &res {
            found.push(optimise_initial(&self.config, objective, &xs, r, n, d)?);
        }
        let mut reports = Vec::with_capacity(found.len());
        for (j, (hp, report)) in found.into_iter().enumerate() {
            self.restart_output(j, hp);
            reports.push(report);
        }
        Ok(reports)
    }

    /// Output `j` starts again, empty, from `hp` (and so does its learner).
    fn restart_output(&mut self, j: usize, hp: Hyperparameters) {
        let settings = Self::settings(&self.config);
        let phase = rebuild_phase(&settings, j, self.outputs.len());
        self.outputs[j] = SparseOnlineGp::new(hp, settings);
        self.outputs[j].since_rebuild = phase;
        if self.config.optimise {
            self.learners[j] = HyperLearner::new(
                &self.outputs[j],
                self.config.learn_objective,
                self.config.ncg_options(),
                None,
            )
            .with_safeguards(self.config.validate_swap, self.config.restart_growth);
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
                for (l, gp) in self.learners.iter_mut().zip(&mut self.outputs) {
                    l.step(gp);
                }
            }
        }
        Ok(FitReport {
            samples: n,
            refused,
            optimisations: (0..self.front.n_out)
                .map(|j| self.learners.get(j).and_then(|l| l.last_report().cloned()))
                .collect(),
        })
    }

    /// Noise variance of output `j` in raw output units.
    pub fn noise_variance(&self, j: usize) -> f64 {
        let s = self.front.norm.norm_out[j];
        s * s * self.outputs[j].hyperparameters().noise_variance()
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
                    learning_runs: self.learners.get(j).map_or(0, |l| l.runs()),
                    learning: self.learners.get(j).is_some_and(|l| l.is_running()),
                    hyperparameters: gp.hyperparameters().clone(),
                })
                .collect(),
            outliers: self.outliers,
        }
    }

    /// The model as JSON (everything needed to resume learning, except the prior).
    /// Refuses ([`GpError::InvalidModel`], naming the field) a model that
    /// [`Sogp::from_json`] would refuse, e.g. one holding a non-finite number.
    pub fn to_json(&self) -> Result<String> {
        self.validate()?;
        persist::to_json(self)
    }

    /// A model from JSON (re-attach the prior with [`Sogp::set_prior`]). The model is
    /// validated whole before anything is allocated for it: sizes against
    /// [`crate::limits`], every array length consistent with `n_in`, `n_out`, the
    /// capacity and the window, counts within the capacity, every number finite and
    /// within its bound, hyperparameters positive, the configuration valid and
    /// consistent with the outputs, `C` and `Q` symmetric and `Q` positive definite; the
    /// error ([`GpError::InvalidModel`]) names the field.
    pub fn from_json(s: &str) -> Result<Self> {
        let mut m: Self = persist::from_json(s)?;
        m.validate()?;
        m.restore();
        Ok(m)
    }

    /// Saves the model as JSON (refusing as [`Sogp::to_json`] does).
    pub fn save(&self, path: impl AsRef<Path>) -> Result<()> {
        persist::save_text(&self.to_json()?, path.as_ref())
    }

    /// Loads a model saved by [`Sogp::save`], validated as by [`Sogp::from_json`].
    pub fn load(path: impl AsRef<Path>) -> Result<Self> {
        Self::from_json(&persist::read_text(path.as_ref())?)
    }

    /// The checks of [`Sogp::from_json`].
    fn validate(&self) -> Result<()> {
        let cfg = &self.config;
        self.front.validate_with_config(cfg)?;
        crate::limits::check_counts("", &[("outliers", self.outliers)])?;
        let (n_in, n_out) = (self.front.n_in, self.front.n_out);
        Self::check_memory(cfg, n_in, n_out).map_err(|e| invalid_model("config", e.to_string()))?;
        self.front.validate_against(cfg, self.outputs.len())?;
        let settings = Self::settings(cfg);
        for (j, gp) in self.outputs.iter().enumerate() {
            if gp.settings != settings {
                return Err(invalid_model(
                    format!("outputs[{j}].settings"),
                    "do not match the configuration",
                ));
            }
            gp.validate(&format!("outputs[{j}]"), n_in)?;
        }
        let expected = if cfg.optimise { n_out } else { 0 };
        if self.learners.len() != expected {
            return Err(invalid_model(
                "learners",
                format!(
                    "has {} learners, expected {expected} (optimise = {})",
                    self.learners.len(),
                    cfg.optimise
                ),
            ));
        }
        for (j, (l, gp)) in self.learners.iter().zip(&self.outputs).enumerate() {
            if l.objective() != cfg.learn_objective {
                return Err(invalid_model(
                    format!("learners[{j}].objective"),
                    "does not match learn_objective of the configuration",
                ));
            }
            l.validate(&format!("learners[{j}]"), gp)?;
        }
        if self.next_learner >= self.learners.len().max(1) {
            return Err(invalid_model(
                "next_learner",
                format!("{} is not an output", self.next_learner),
            ));
        }
        Ok(())
    }

    fn restore(&mut self) {
        self.scratch.ensure(self.front.n_in + self.front.n_out);
        for gp in &mut self.outputs {
            gp.restore();
        }
        for (l, gp) in self.learners.iter_mut().zip(&self.outputs) {
            l.restore(gp);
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
