//! SPGP (FITC) regression for `n_out` outputs: one [`FitcGp`] per output with its own
//! pseudo-inputs and hyperparameters, normalisation and a prior mean (thesis 5.3).

use std::path::Path;

use nalgebra::DMatrix;
use serde::{Deserialize, Serialize};

use crate::config::GpConfig;
use crate::error::{GpError, Result, at_most, invalid_model};
use crate::fitc::FitcGp;
use crate::frontend::Frontend;
use crate::hyperlearn::LearnStatus;
use crate::init::{initial_batch_hyperparameters, initial_hyperparameters};
use crate::limits::{Model, check_memory};
use crate::persist;
use crate::pretrain::optimise_initial;
use crate::prior::SharedPrior;
use crate::rng::SplitMix64;
use crate::scratch::Scratch;
use crate::sogp::is_zero;
use crate::sparse_evidence::SparseObjective;
use crate::stats::{FitReport, OptimiseReport};

/// Default number of pseudo-inputs (thesis 5.3.1: 35).
pub const DEFAULT_CAPACITY: usize = 35;
/// Default buffer of samples for (re-)optimisation.
pub const DEFAULT_WINDOW: usize = 2000;
/// Default jitter on `K_M`.
pub const DEFAULT_JITTER: f64 = 1e-6;

/// Statistics of one output of an [`Spgp`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SpgpOutputStats {
    /// Pseudo-inputs in use.
    pub pseudo_inputs: usize,
    /// Samples in the posterior.
    pub samples: u64,
    /// Samples buffered for re-optimisation.
    pub buffered: usize,
    /// Completed optimisations.
    pub learning_runs: u64,
    /// Optimisations whose result was swapped in.
    pub swaps: u64,
    /// Whether an optimisation is in progress.
    pub learning: bool,
    /// Hyperparameters in use (normalised units).
    pub hyperparameters: crate::kernel::Hyperparameters,
}

/// Statistics of an [`Spgp`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SpgpStats {
    /// Per output.
    pub outputs: Vec<SpgpOutputStats>,
    /// Samples refused by the outlier gate ([`GpConfig::outlier_gate`]).
    #[serde(default)]
    pub outliers: u64,
}

/// SPGP / FITC regression with `n_out` outputs.
///
/// ```
/// use invdyn_sogp::{GpConfig, Spgp};
/// use nalgebra::DMatrix;
///
/// let x = DMatrix::from_fn(200, 1, |i, _| i as f64 / 20.0);
/// let y = DMatrix::from_fn(200, 1, |i, _| (i as f64 / 20.0).sin());
/// let cfg = GpConfig { capacity: Some(10), max_iterations: 20, ..GpConfig::default() };
/// let mut gp = Spgp::new(cfg, 1, 1)?;
/// gp.fit(&x, &y)?;
/// let (mut mean, mut var) = ([0.0], [0.0]);
/// gp.predict(&[5.02], &mut mean, &mut var)?;
/// assert!((mean[0] - 5.02f64.sin()).abs() < 0.05);
/// # Ok::<(), invdyn_sogp::GpError>(())
/// ```
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Spgp {
    config: GpConfig,
    front: Frontend,
    outputs: Vec<FitcGp>,
    next_learner: usize,
    /// Samples refused by the outlier gate.
    #[serde(default, skip_serializing_if = "is_zero")]
    outliers: u64,
    #[serde(skip)]
    scratch: Scratch,
}

impl Spgp {
    /// A model with no data for `n_in` inputs and `n_out` outputs. The first `capacity`
    /// distinct samples of [`Spgp::update`] become pseudo-inputs; [`Spgp::fit`] chooses
    /// them (and unset hyperparameters) from a batch instead.
    ///
    /// The configuration is validated whole first ([`GpConfig::validate`]), and the
    /// sizes (`n_in`, `n_out`, `capacity`, `window`) against [`crate::limits`], including
    /// the memory budget [`MAX_MODEL_BYTES`](crate::limits::MAX_MODEL_BYTES) for all
    /// buffers, before anything is allocated.
    pub fn new(config: GpConfig, n_in: usize, n_out: usize) -> Result<Self> {
        let front = Frontend::new(&config, n_in, n_out)?;
        Self::check_memory(&config, n_in, n_out)?;
        let hp = initial_hyperparameters(&config, &[], &[], 0, n_in)?;
        let outputs = (0..n_out)
            .map(|_| Self::make(&config, hp.clone()))
            .collect();
        Ok(Self {
            scratch: Scratch::new(n_in + n_out),
            config,
            front,
            outputs,
            next_learner: 0,
            outliers: 0,
        })
    }

    fn check_memory(config: &GpConfig, n_in: usize, n_out: usize) -> Result<()> {
        check_memory(
            Model::Spgp,
            config,
            config.capacity.unwrap_or(DEFAULT_CAPACITY),
            config.window.unwrap_or(DEFAULT_WINDOW),
            n_in,
            n_out,
            (DEFAULT_CAPACITY, DEFAULT_WINDOW),
        )
    }

    fn make(config: &GpConfig, hp: crate::kernel::Hyperparameters) -> FitcGp {
        FitcGp::new(
            hp,
            config.capacity.unwrap_or(DEFAULT_CAPACITY),
            config.window.unwrap_or(DEFAULT_WINDOW),
            config.jitter.unwrap_or(DEFAULT_JITTER),
            config.ncg_options(),
        )
    }

    /// Attaches (or removes) the prior mean function.
    pub fn set_prior(&mut self, prior: Option<SharedPrior>) {
        self.front.prior = prior;
    }

    /// Builder form of [`Spgp::set_prior`].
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
    pub fn output(&self, j: usize) -> &FitcGp {
        &self.outputs[j]
    }

    /// Thesis 5.3's initialisation: optimises each output's initial hyperparameters
    /// offline on a batch (rows are samples; e.g. recorded motor babbling) by the FITC
    /// likelihood on a random subset of the batch, its first `capacity` points as
    /// pseudo-inputs (see [`crate::pretrain`]), and starts the model from them (no
    /// pseudo-inputs or data kept: the first samples of [`Spgp::update`] become the
    /// pseudo-inputs, as without a batch). Only for a model that has learned nothing yet.
    /// Returns one report per output.
    pub fn initialise_hyperparameters(
        &mut self,
        x: &DMatrix<f64>,
        y: &DMatrix<f64>,
    ) -> Result<Vec<OptimiseReport>> {
        if self.outputs.iter().any(|g| !g.pseudo_inputs().is_empty()) {
            return Err(GpError::InvalidData(
                "initial hyperparameters can only be set before the model learns".into(),
            ));
        }
        let (xs, res) = self.front.batch(x, y)?;
        let (n, d) = (x.nrows(), self.front.n_in);
        let mut found = Vec::with_capacity(res.len());
        for r in &res {
            found.push(optimise_initial(
                &self.config,
                SparseObjective::Fitc,
                &xs,
                r,
                n,
                d,
            )?);
        }
        let mut reports = Vec::with_capacity(found.len());
        for (j, (hp, report)) in found.into_iter().enumerate() {
            self.outputs[j] = Self::make(&self.config, hp);
            reports.push(report);
        }
        Ok(reports)
    }

    /// Batch training: hyperparameters from the configuration or the data, pseudo-inputs
    /// a seeded random subset of the inputs; if `optimise`, both learned jointly by NCG
    /// on the FITC likelihood of a seeded subset of at most `window` samples; finally
    /// the posterior of the whole batch (`O(N M^2)`). On error the model is unchanged.
    pub fn fit(&mut self, x: &DMatrix<f64>, y: &DMatrix<f64>) -> Result<FitReport> {
        let (xs, res) = self.front.batch(x, y)?;
        let n = x.nrows();
        let d = self.front.n_in;
        let window = self.config.window.unwrap_or(DEFAULT_WINDOW).max(1);
        let mut outputs = Vec::with_capacity(self.front.n_out);
        let mut reports = Vec::with_capacity(self.front.n_out);
        for (j, r) in res.iter().enumerate() {
            let seed = self.config.seed.wrapping_add(j as u64);
            let hp = initial_batch_hyperparameters(&self.config, &xs, r, n, d)?;
            let mut gp = Self::make(&self.config, hp);
            if !gp.init_pseudo_inputs(&xs, n, seed) {
                return Err(GpError::NotPositiveDefinite(
                    "K_M of the initial pseudo-inputs",
                ));
            }
            let report = if self.config.optimise {
                let (sx, sy) = if n > window {
                    let idx = SplitMix64::new(seed ^ 0x5eed).subset(n, window);
                    let mut sx = Vec::with_capacity(window * d);
                    let mut sy = Vec::with_capacity(window);
                    for &i in &idx {
                        sx.extend_from_slice(&xs[i * d..(i + 1) * d]);
                        sy.push(r[i]);
                    }
                    (sx, sy)
                } else {
                    (xs.clone(), r.clone())
                };
                gp.optimise_on(&sx, &sy, sy.len())
            } else {
                None
            };
            gp.fit_posterior_checked(&xs, r, n).map_err(|e| match e {
                GpError::NonFiniteUpdate { field, .. } => {
                    GpError::NonFiniteUpdate { output: j, field }
                }
                e => e,
            })?;
            outputs.push(gp);
            reports.push(report);
        }
        self.outputs = outputs;
        Ok(FitReport {
            samples: n,
            refused: 0,
            optimisations: reports,
        })
    }

    /// Incremental update with one sample and the attached prior: `O(M^2 + M D)` per
    /// output, allocation-free (also when it refuses).
    ///
    /// The update is transactional: the model is unchanged (bit for bit) when it returns
    /// an error, which it does for wrong lengths ([`GpError::WrongLength`]), NaN or
    /// infinite values, also in the prior's output ([`GpError::NonFinite`]), finite
    /// values above [`MAX_MAGNITUDE`](crate::limits::MAX_MAGNITUDE) in original or
    /// normalised units ([`GpError::TooLarge`]), a sample that would make the posterior
    /// of any output non-finite or larger than [`MAX_STATE`](crate::limits::MAX_STATE)
    /// ([`GpError::NonFiniteUpdate`]: checked before the update where possible, else the
    /// committed outputs are rolled back from preallocated copies), and, with
    /// [`GpConfig::outlier_gate`], an outlier ([`GpError::Outlier`]; counted in
    /// [`SpgpStats::outliers`]).
    pub fn update(&mut self, x: &[f64], y: &[f64]) -> Result<()> {
        self.update_inner(x, y, None)
    }

    /// As [`Spgp::update`] with the prior mean `m(x)` given by the caller.
    pub fn update_with_prior(&mut self, x: &[f64], y: &[f64], prior: &[f64]) -> Result<()> {
        self.update_inner(x, y, Some(prior))
    }

    fn update_inner(&mut self, x: &[f64], y: &[f64], prior: Option<&[f64]>) -> Result<()> {
        let (n_in, n_out) = (self.front.n_in, self.front.n_out);
        let buf = self.scratch.get_mut(n_in + n_out);
        let (xs, r) = buf.split_at_mut(n_in);
        self.front.residuals(x, y, prior, xs, r)?;
        if let Some(limit) = self.config.outlier_gate {
            let mut worst: Option<(usize, f64)> = None;
            for (j, (gp, &rj)) in self.outputs.iter().zip(r.iter()).enumerate() {
                let (mu, var) = gp.predict(xs);
                let sn2 = gp.hyperparameters().noise_variance();
                let score = (rj - mu).abs() / (var + sn2).sqrt();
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
        for (output, (gp, &rj)) in self.outputs.iter_mut().zip(r.iter()).enumerate() {
            gp.prepare(xs, rj)
                .map_err(|field| GpError::NonFiniteUpdate { output, field })?;
        }
        for output in 0..n_out {
            if let Err(field) = self.outputs[output].commit(xs, r[output]) {
                for gp in &mut self.outputs[..output] {
                    gp.rollback();
                }
                return Err(GpError::NonFiniteUpdate { output, field });
            }
        }
        Ok(())
    }

    /// One bounded step of incremental re-optimisation: advances the optimisation of one
    /// output (round robin) by about [`GpConfig::learn_step_flops`] floating-point
    /// operations of FITC evaluation on its buffer (an evaluation spans several steps).
    pub fn learn_step(&mut self) -> Option<(usize, LearnStatus)> {
        if !self.config.optimise {
            return None;
        }
        let j = self.next_learner % self.outputs.len();
        self.next_learner = (j + 1) % self.outputs.len();
        let budget = self.config.step_budget();
        Some((j, self.outputs[j].learn_step_with_budget(budget)))
    }

    /// Ends every running re-optimisation now and swaps in the best pseudo-inputs and
    /// hyperparameters found so far if they improved the likelihood.
    pub fn apply_learned_now(&mut self) {
        for gp in &mut self.outputs {
            gp.apply_now();
        }
    }

    /// Predictive mean and latent variance of every output (3.16): `O(M D)` mean,
    /// `O(M^2)` variance per output, allocation-free. Add [`Spgp::noise_variance`] for
    /// the variance of a new observation. A result that would not be finite is an error
    /// ([`GpError::NonFiniteResult`]).
    pub fn predict(&self, x: &[f64], mean_out: &mut [f64], var_out: &mut [f64]) -> Result<()> {
        self.predict_inner(x, None, mean_out, Some(var_out))
    }

    /// Predictive mean only, `O(M D)` per output.
    pub fn predict_mean(&self, x: &[f64], mean_out: &mut [f64]) -> Result<()> {
        self.predict_inner(x, None, mean_out, None)
    }

    /// As [`Spgp::predict`] with the prior mean `m(x)` given by the caller.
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

    /// Noise variance of output `j` in raw output units.
    pub fn noise_variance(&self, j: usize) -> f64 {
        let s = self.front.norm.norm_out[j];
        s * s * self.outputs[j].hyperparameters().noise_variance()
    }

    /// Statistics.
    pub fn stats(&self) -> SpgpStats {
        SpgpStats {
            outputs: self
                .outputs
                .iter()
                .map(|gp| {
                    let (runs, swaps) = gp.learning_runs();
                    SpgpOutputStats {
                        pseudo_inputs: gp.pseudo_inputs().len() / self.front.n_in,
                        samples: gp.samples(),
                        buffered: gp.data().len(),
                        learning_runs: runs,
                        swaps,
                        learning: gp.is_learning(),
                        hyperparameters: gp.hyperparameters().clone(),
                    }
                })
                .collect(),
            outliers: self.outliers,
        }
    }

    /// The model as JSON (re-attach the prior after loading). Refuses
    /// ([`GpError::InvalidModel`], naming the field) a model that [`Spgp::from_json`]
    /// would refuse, e.g. one holding a non-finite number.
    pub fn to_json(&self) -> Result<String> {
        self.validate()?;
        persist::to_json(self)
    }

    /// A model from JSON. The model is validated whole before anything is allocated for
    /// it: sizes against [`crate::limits`], every array length consistent with `n_in`,
    /// `n_out`, the capacity and the buffer, counts within them, every number finite
    /// and within its bound, hyperparameters positive, the configuration valid and
    /// consistent with the outputs, `L` the Cholesky factor of `K_M` of the
    /// pseudo-inputs; the error ([`GpError::InvalidModel`]) names the field.
    pub fn from_json(s: &str) -> Result<Self> {
        let mut m: Self = persist::from_json(s)?;
        m.validate()?;
        m.restore();
        Ok(m)
    }

    /// Saves the model as JSON (refusing as [`Spgp::to_json`] does).
    pub fn save(&self, path: impl AsRef<Path>) -> Result<()> {
        persist::save_text(&self.to_json()?, path.as_ref())
    }

    /// Loads a model saved by [`Spgp::save`], validated as by [`Spgp::from_json`].
    pub fn load(path: impl AsRef<Path>) -> Result<Self> {
        Self::from_json(&persist::read_text(path.as_ref())?)
    }

    /// The checks of [`Spgp::from_json`].
    fn validate(&self) -> Result<()> {
        let cfg = &self.config;
        self.front.validate_with_config(cfg)?;
        crate::limits::check_counts("", &[("outliers", self.outliers)])?;
        let (n_in, n_out) = (self.front.n_in, self.front.n_out);
        Self::check_memory(cfg, n_in, n_out).map_err(|e| invalid_model("config", e.to_string()))?;
        self.front.validate_against(cfg, self.outputs.len())?;
        let capacity = cfg.capacity.unwrap_or(DEFAULT_CAPACITY);
        let window = cfg.window.unwrap_or(DEFAULT_WINDOW);
        let jitter = cfg.jitter.unwrap_or(DEFAULT_JITTER);
        for (j, gp) in self.outputs.iter().enumerate() {
            let path = format!("outputs[{j}]");
            if gp.capacity() != capacity || gp.data().capacity() != window {
                return Err(invalid_model(
                    path,
                    format!(
                        "capacity {} and buffer {} do not match the configuration ({capacity}, {window})",
                        gp.capacity(),
                        gp.data().capacity()
                    ),
                ));
            }
            if gp.jitter() != jitter {
                return Err(invalid_model(
                    format!("{path}.jitter"),
                    "does not match the configuration",
                ));
            }
            gp.validate(&path, n_in)?;
        }
        if self.next_learner >= n_out {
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
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_failure_in_one_output_rolls_back_the_others() {
        let cfg = GpConfig {
            capacity: Some(4),
            window: Some(10),
            optimise: false,
            ..GpConfig::default()
        };
        let mut m = Spgp::new(cfg, 2, 3).unwrap();
        for i in 0..12 {
            let x = [(i as f64 * 0.7).sin() * 2.0, (i as f64 * 1.3).cos() * 2.0];
            m.update(&x, &[x[0], x[1], 1.0]).unwrap();
        }
        m.outputs[1].poison_lb();
        let before = persist::to_json(&m).unwrap();
        // Output 0 commits, output 1 fails after its commit: both are undone, output 2
        // is never touched.
        match m.update(&[0.3, 0.1], &[0.3, 0.1, 1.0]) {
            Err(GpError::NonFiniteUpdate { output, field }) => {
                assert_eq!((output, field), (1, "w"))
            }
            other => panic!("{other:?}"),
        }
        assert_eq!(persist::to_json(&m).unwrap(), before);
        // Saving refuses the poisoned model, naming the field.
        match m.to_json() {
            Err(GpError::InvalidModel { field, .. }) => assert_eq!(field, "outputs[1].post.lb[1]"),
            other => panic!("{other:?}"),
        }
    }
}
