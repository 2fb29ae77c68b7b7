//! SPGP (FITC) regression for `n_out` outputs: one [`FitcGp`] per output with its own
//! pseudo-inputs and hyperparameters, normalisation and a prior mean (thesis 5.3).

use std::path::Path;

use nalgebra::DMatrix;
use serde::{Deserialize, Serialize};

use crate::config::GpConfig;
use crate::error::{GpError, Result};
use crate::fitc::FitcGp;
use crate::frontend::Frontend;
use crate::hyperlearn::LearnStatus;
use crate::init::initial_hyperparameters;
use crate::persist;
use crate::prior::SharedPrior;
use crate::rng::SplitMix64;
use crate::scratch::Scratch;
use crate::stats::FitReport;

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
    #[serde(skip)]
    scratch: Scratch,
}

impl Spgp {
    /// A model with no data for `n_in` inputs and `n_out` outputs. The first `capacity`
    /// distinct samples of [`Spgp::update`] become pseudo-inputs; [`Spgp::fit`] chooses
    /// them (and unset hyperparameters) from a batch instead.
    pub fn new(config: GpConfig, n_in: usize, n_out: usize) -> Result<Self> {
        let front = Frontend::new(&config, n_in, n_out)?;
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
        })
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
            let hp = initial_hyperparameters(&self.config, &xs, r, n, d)?;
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
            if !gp.fit_posterior(&xs, r, n) {
                return Err(GpError::NotPositiveDefinite("K_M"));
            }
            outputs.push(gp);
            reports.push(report);
        }
        self.outputs = outputs;
        Ok(FitReport {
            samples: n,
            optimisations: reports,
        })
    }

    /// Incremental update with one sample and the attached prior: `O(M^2 + M D)` per
    /// output, allocation-free. Bad input is rejected and the model is unchanged.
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
        for (gp, &rj) in self.outputs.iter_mut().zip(r.iter()) {
            gp.add(xs, rj);
        }
        Ok(())
    }

    /// One bounded step of incremental re-optimisation: advances the optimisation of one
    /// output (round robin) by one FITC evaluation on its buffer.
    pub fn learn_step(&mut self) -> Option<(usize, LearnStatus)> {
        if !self.config.optimise {
            return None;
        }
        let j = self.next_learner % self.outputs.len();
        self.next_learner = (j + 1) % self.outputs.len();
        Some((j, self.outputs[j].learn_step()))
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
    /// the variance of a new observation.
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
        })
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
        }
    }

    /// The model as JSON (re-attach the prior after loading).
    pub fn to_json(&self) -> Result<String> {
        persist::to_json(self)
    }

    /// A model from JSON.
    pub fn from_json(s: &str) -> Result<Self> {
        let mut m: Self = persist::from_json(s)?;
        m.restore();
        Ok(m)
    }

    /// Saves the model as JSON.
    pub fn save(&self, path: impl AsRef<Path>) -> Result<()> {
        persist::save_json(self, path.as_ref())
    }

    /// Loads a model saved by [`Spgp::save`].
    pub fn load(path: impl AsRef<Path>) -> Result<Self> {
        let mut m: Self = persist::load_json(path.as_ref())?;
        m.restore();
        Ok(m)
    }

    fn restore(&mut self) {
        self.scratch.ensure(self.front.n_in + self.front.n_out);
        for gp in &mut self.outputs {
            gp.restore();
        }
    }
}
