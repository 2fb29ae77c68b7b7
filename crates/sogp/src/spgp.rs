//! SPGP (FITC) regression for `n_out` outputs: one [`FitcGp`] per output with its own
//! pseudo-inputs and hyperparameters, normalisation and a prior mean (thesis 5.3).

use nalgebra::DMatrix;
use serde::{Deserialize, Serialize};

use crate::config::GpConfig;
use crate::error::{GpError, Result, invalid_model};
use crate::fitc::FitcGp;
use crate::frontend::Frontend;
use crate::hyperlearn::LearnStatus;
use crate::init::initial_batch_hyperparameters;
use crate::kernel::Hyperparameters;
use crate::limits::{Model, check_memory};
use crate::multi::{MultiOutput, OutputGp, round_robin};
use crate::rng::SplitMix64;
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
    pub hyperparameters: Hyperparameters,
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

/// SPGP / FITC regression with `n_out` outputs: pseudo-inputs and hyperparameters
/// learned jointly ([`Spgp::fit`], [`Spgp::learn_step`]), incremental rank-one updates.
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
pub type Spgp = MultiOutput<FitcGp>;

/// What an [`Spgp`] holds besides its outputs: whose turn it is to learn.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct SpgpShared {
    next_learner: usize,
}

fn make(config: &GpConfig, hp: Hyperparameters) -> FitcGp {
    FitcGp::new(
        hp,
        config.capacity.unwrap_or(DEFAULT_CAPACITY),
        config.window.unwrap_or(DEFAULT_WINDOW),
        config.jitter.unwrap_or(DEFAULT_JITTER),
        config.ncg_options(),
    )
    .with_trust(config.hyper_trust)
}

impl OutputGp for FitcGp {
    type Shared = SpgpShared;
    type Saved = Self;

    fn fresh(config: &GpConfig, hp: Hyperparameters, _j: usize, _n_out: usize) -> Self {
        make(config, hp)
    }

    fn fresh_shared(_: &GpConfig, _: &[Self]) -> SpgpShared {
        SpgpShared { next_learner: 0 }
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

    fn hyperparameters(&self) -> &Hyperparameters {
        FitcGp::hyperparameters(self)
    }

    fn predict_mean(&self, x: &[f64]) -> f64 {
        FitcGp::predict_mean(self, x)
    }

    fn predict(&self, x: &[f64]) -> (f64, f64) {
        FitcGp::predict(self, x)
    }

    fn prepare(&mut self, output: usize, x: &[f64], r: f64) -> Result<()> {
        FitcGp::prepare(self, x, r).map_err(|field| GpError::NonFiniteUpdate { output, field })
    }

    fn commit(&mut self, output: usize, x: &[f64], r: f64) -> Result<()> {
        FitcGp::commit(self, x, r).map_err(|field| GpError::NonFiniteUpdate { output, field })
    }

    fn rollback(&mut self) {
        FitcGp::rollback(self)
    }

    fn build(_: &GpConfig, _: &Frontend, saved: Vec<Self>) -> Result<Vec<Self>> {
        Ok(saved)
    }

    fn validate(m: &Spgp, _built: bool) -> Result<()> {
        let cfg = &m.config;
        let (n_in, n_out) = (m.front.n_in, m.front.n_out);
        <Self as OutputGp>::check_memory(cfg, n_in, n_out)
            .map_err(|e| invalid_model("config", e.to_string()))?;
        m.front.validate_against(cfg, m.outputs.len())?;
        let capacity = cfg.capacity.unwrap_or(DEFAULT_CAPACITY);
        let window = cfg.window.unwrap_or(DEFAULT_WINDOW);
        let jitter = cfg.jitter.unwrap_or(DEFAULT_JITTER);
        for (j, gp) in m.outputs.iter().enumerate() {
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
        if m.shared.next_learner >= n_out {
            return Err(invalid_model(
                "next_learner",
                format!("{} is not an output", m.shared.next_learner),
            ));
        }
        Ok(())
    }

    fn restore(outputs: &mut [Self], _: &mut SpgpShared) {
        for gp in outputs {
            gp.restore();
        }
    }
}

impl MultiOutput<FitcGp> {
    /// Thesis 5.3's initialisation: optimises each output's initial hyperparameters
    /// offline on a batch (rows are samples; e.g. recorded motor babbling) by the FITC
    /// likelihood on a random subset of the batch, its first `capacity` points as
    /// pseudo-inputs, and starts the model from them (no
    /// pseudo-inputs or data kept: the first samples of [`Spgp::update`] become the
    /// pseudo-inputs, as without a batch). Only for a model that has learned nothing yet.
    /// Returns one report per output.
    pub fn initialise_hyperparameters(
        &mut self,
        x: &DMatrix<f64>,
        y: &DMatrix<f64>,
    ) -> Result<Vec<OptimiseReport>> {
        let fresh = self.outputs.iter().all(|g| g.pseudo_inputs().is_empty());
        self.pretrain(fresh, SparseObjective::Fitc, x, y, |m, j, hp| {
            m.outputs[j] = make(&m.config, hp);
        })
    }

    /// Batch training: hyperparameters from the configuration or the data, pseudo-inputs
    /// a seeded random subset of the inputs; if `optimise`, both learned jointly by NCG
    /// (at most [`GpConfig::fit_max_iterations`] iterations; later `learn_step`s use
    /// `max_iterations`) on the FITC likelihood of a seeded subset of at most `window`
    /// samples; finally
    /// the posterior of the whole batch (`O(N M^2)`). On error the model is unchanged.
    pub fn fit(&mut self, x: &DMatrix<f64>, y: &DMatrix<f64>) -> Result<FitReport> {
        let (xs, res) = self.front.batch(x, y)?;
        let n = x.nrows();
        let d = self.front.n_in;
        let window = self.config.window.unwrap_or(DEFAULT_WINDOW).max(1);
        let mut outputs = Vec::with_capacity(self.front.n_out);
        let mut reports = Vec::with_capacity(self.front.n_out);
        let fit_options = self.config.fit_ncg_options();
        for (j, r) in res.iter().enumerate() {
            let seed = self.config.seed.wrapping_add(j as u64);
            let hp = initial_batch_hyperparameters(&self.config, &xs, r, n, d)?;
            let mut gp = make(&self.config, hp);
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
                gp.optimise_on_with(&sx, &sy, sy.len(), &fit_options)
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

    /// One bounded step of incremental re-optimisation: advances the optimisation of one
    /// output (round robin) by about [`GpConfig::learn_step_flops`] floating-point
    /// operations of FITC evaluation on its buffer (an evaluation spans several steps).
    pub fn learn_step(&mut self) -> Option<(usize, LearnStatus)> {
        if !self.config.optimise {
            return None;
        }
        let j = round_robin(&mut self.shared.next_learner, self.outputs.len())?;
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
        let before = crate::persist::to_json(&m).unwrap();
        // Output 0 commits, output 1 fails after its commit: both are undone, output 2
        // is never touched.
        match m.update(&[0.3, 0.1], &[0.3, 0.1, 1.0]) {
            Err(GpError::NonFiniteUpdate { output, field }) => {
                assert_eq!((output, field), (1, "w"))
            }
            other => panic!("{other:?}"),
        }
        assert_eq!(crate::persist::to_json(&m).unwrap(), before);
        // Saving refuses the poisoned model, naming the field.
        match m.to_json() {
            Err(GpError::InvalidModel { field, .. }) => assert_eq!(field, "outputs[1].post.lb[1]"),
            other => panic!("{other:?}"),
        }
    }
}
