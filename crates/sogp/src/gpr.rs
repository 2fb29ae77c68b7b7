//! Exact GP regression for `n_out` outputs: one [`ExactGp`] per output, each with its
//! own hyperparameters, on normalised inputs, with an optional prior mean (thesis 5.3).

use std::path::Path;

use nalgebra::DMatrix;
use serde::{Deserialize, Serialize};

use crate::config::GpConfig;
use crate::error::{GpError, Result};
use crate::exact::ExactGp;
use crate::frontend::Frontend;
use crate::init::initial_hyperparameters;
use crate::persist;
use crate::prior::SharedPrior;
use crate::scratch::Scratch;
use crate::stats::FitReport;

/// Default number of points an exact GP can hold before its first `fit`.
const DEFAULT_CAPACITY: usize = 1000;
/// Default size of the subset the hyperparameters are optimised on.
const DEFAULT_WINDOW: usize = 1000;

/// Statistics of a [`Gpr`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct GprStats {
    /// Training points held (the same for every output).
    pub points: usize,
    /// Capacity in points.
    pub capacity: usize,
    /// Single-point updates since construction.
    pub updates: u64,
}

/// Exact GP regression with `n_out` outputs.
///
/// ```
/// use invdyn_sogp::{GpConfig, Gpr};
/// use nalgebra::DMatrix;
///
/// let x = DMatrix::from_fn(30, 1, |i, _| i as f64 / 10.0);
/// let y = DMatrix::from_fn(30, 1, |i, _| (i as f64 / 10.0).sin());
/// let mut gpr = Gpr::new(GpConfig::default(), 1, 1)?;
/// gpr.fit(&x, &y)?;
/// let (mut mean, mut var) = ([0.0], [0.0]);
/// gpr.predict(&[1.05], &mut mean, &mut var)?;
/// assert!((mean[0] - 1.05f64.sin()).abs() < 0.05);
/// # Ok::<(), invdyn_sogp::GpError>(())
/// ```
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Gpr {
    config: GpConfig,
    front: Frontend,
    outputs: Vec<ExactGp>,
    updates: u64,
    #[serde(skip)]
    scratch: Scratch,
}

impl Gpr {
    /// An empty model for `n_in` inputs and `n_out` outputs. Hyperparameters not given in
    /// `config` are placeholders until [`Gpr::fit`] chooses them from the data.
    pub fn new(config: GpConfig, n_in: usize, n_out: usize) -> Result<Self> {
        let front = Frontend::new(&config, n_in, n_out)?;
        let hp = initial_hyperparameters(&config, &[], &[], 0, n_in)?;
        let cap = config.capacity.unwrap_or(DEFAULT_CAPACITY);
        let outputs = (0..n_out).map(|_| ExactGp::new(hp.clone(), cap)).collect();
        Ok(Self {
            config,
            front,
            outputs,
            updates: 0,
            scratch: Scratch::new(n_in + n_out),
        })
    }

    /// Attaches (or removes) the prior mean function.
    pub fn set_prior(&mut self, prior: Option<SharedPrior>) {
        self.front.prior = prior;
    }

    /// Builder form of [`Gpr::set_prior`].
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
    pub fn output(&self, j: usize) -> &ExactGp {
        &self.outputs[j]
    }

    /// Trains on a batch (rows are samples; `x` is `N x n_in`, `y` is `N x n_out`),
    /// replacing all data: hyperparameters start from the configuration or the data and,
    /// if `optimise`, are learned by NCG on a seeded subset of at most `window` points.
    /// On error the model is unchanged.
    pub fn fit(&mut self, x: &DMatrix<f64>, y: &DMatrix<f64>) -> Result<FitReport> {
        let (xs, res) = self.front.batch(x, y)?;
        let n = x.nrows();
        let d = self.front.n_in;
        let cap = self.config.capacity.unwrap_or(0).max(n);
        let window = self.config.window.unwrap_or(DEFAULT_WINDOW).max(1);
        let mut outputs = Vec::with_capacity(self.front.n_out);
        let mut reports = Vec::with_capacity(self.front.n_out);
        for (j, r) in res.iter().enumerate() {
            let hp = initial_hyperparameters(&self.config, &xs, r, n, d)?;
            let mut gp = ExactGp::new(hp, cap);
            gp.set_data(&xs, r)?;
            let report = if self.config.optimise {
                Some(gp.optimise(
                    &self.config.ncg_options(),
                    window,
                    self.config.seed.wrapping_add(j as u64),
                )?)
            } else {
                None
            };
            outputs.push(gp);
            reports.push(report);
        }
        self.outputs = outputs;
        Ok(FitReport {
            samples: n,
            optimisations: reports,
        })
    }

    /// Appends one sample with the attached prior (zero without one); `O(N^2)`,
    /// allocation-free. Fails, leaving the model unchanged, on bad input or when the
    /// capacity is exhausted.
    pub fn update(&mut self, x: &[f64], y: &[f64]) -> Result<()> {
        self.update_inner(x, y, None)
    }

    /// As [`Gpr::update`] with the prior mean `m(x)` given by the caller.
    pub fn update_with_prior(&mut self, x: &[f64], y: &[f64], prior: &[f64]) -> Result<()> {
        self.update_inner(x, y, Some(prior))
    }

    fn update_inner(&mut self, x: &[f64], y: &[f64], prior: Option<&[f64]>) -> Result<()> {
        let (n_in, n_out) = (self.front.n_in, self.front.n_out);
        let buf = self.scratch.get_mut(n_in + n_out);
        let (xs, r) = buf.split_at_mut(n_in);
        self.front.residuals(x, y, prior, xs, r)?;
        if let Some(gp) = self.outputs.iter().find(|g| g.len() == g.capacity()) {
            return Err(GpError::CapacityExhausted {
                what: "training points",
                capacity: gp.capacity(),
            });
        }
        for j in 0..n_out {
            if let Err(e) = self.outputs[j].add(xs, r[j]) {
                for gp in &mut self.outputs[..j] {
                    gp.remove_last();
                }
                return Err(e);
            }
        }
        self.updates += 1;
        Ok(())
    }

    /// Predictive mean and latent variance of every output at `x` with the attached
    /// prior; `O(N^2)` per output, allocation-free. Add the noise variance of output `j`
    /// ([`Gpr::noise_variance`]) for the variance of a new observation.
    pub fn predict(&self, x: &[f64], mean_out: &mut [f64], var_out: &mut [f64]) -> Result<()> {
        self.predict_inner(x, None, mean_out, Some(var_out))
    }

    /// Predictive mean only, `O(N D)` per output.
    pub fn predict_mean(&self, x: &[f64], mean_out: &mut [f64]) -> Result<()> {
        self.predict_inner(x, None, mean_out, None)
    }

    /// As [`Gpr::predict`] with the prior mean `m(x)` given by the caller.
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
        let n_in = self.front.n_in;
        self.scratch.with(n_in, |xs| -> Result<()> {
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
    pub fn stats(&self) -> GprStats {
        GprStats {
            points: self.outputs[0].len(),
            capacity: self.outputs[0].capacity(),
            updates: self.updates,
        }
    }

    /// The model as JSON.
    pub fn to_json(&self) -> Result<String> {
        persist::to_json(self)
    }

    /// A model from JSON (re-attach the prior with [`Gpr::set_prior`]).
    pub fn from_json(s: &str) -> Result<Self> {
        let mut m: Self = persist::from_json(s)?;
        m.restore();
        Ok(m)
    }

    /// Saves the model as JSON.
    pub fn save(&self, path: impl AsRef<Path>) -> Result<()> {
        persist::save_json(self, path.as_ref())
    }

    /// Loads a model saved by [`Gpr::save`].
    pub fn load(path: impl AsRef<Path>) -> Result<Self> {
        let mut m: Self = persist::load_json(path.as_ref())?;
        m.restore();
        Ok(m)
    }

    fn restore(&mut self) {
        let n = self.front.n_in + self.front.n_out;
        self.scratch.ensure(n);
    }
}
