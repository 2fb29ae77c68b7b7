//! Exact GP regression for `n_out` outputs: one [`ExactGp`] per output, each with its
//! own hyperparameters, on normalised inputs, with an optional prior mean (thesis 5.3).

use std::path::Path;

use nalgebra::DMatrix;
use serde::{Deserialize, Serialize};

use crate::config::GpConfig;
use crate::error::{GpError, Result, at_most, invalid_model};
use crate::exact::{ExactGp, ExactGpState};
use crate::frontend::Frontend;
use crate::init::initial_hyperparameters;
use crate::limits::{MAX_CAPACITY, Model, check_memory};
use crate::online::check_hyperparameters;
use crate::persist;
use crate::prior::SharedPrior;
use crate::scratch::Scratch;
use crate::sogp::is_zero;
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
    /// Samples refused by the outlier gate ([`GpConfig::outlier_gate`]).
    #[serde(default)]
    pub outliers: u64,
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
    /// Samples refused by the outlier gate.
    #[serde(default, skip_serializing_if = "is_zero")]
    outliers: u64,
    #[serde(skip)]
    scratch: Scratch,
}

/// A saved [`Gpr`] before its outputs are built (so that their sizes can be checked
/// against the memory budget first).
#[derive(Deserialize)]
struct GprFile {
    config: GpConfig,
    front: Frontend,
    outputs: Vec<ExactGpState>,
    updates: u64,
    #[serde(default)]
    outliers: u64,
}

impl Gpr {
    /// An empty model for `n_in` inputs and `n_out` outputs. Hyperparameters not given in
    /// `config` are placeholders until [`Gpr::fit`] chooses them from the data.
    ///
    /// The configuration is validated whole first ([`GpConfig::validate`]), and the
    /// sizes (`n_in`, `n_out`, `capacity`) against [`crate::limits`], including the
    /// memory budget [`MAX_MODEL_BYTES`](crate::limits::MAX_MODEL_BYTES) for the
    /// `capacity x capacity` factor of every output, before anything is allocated.
    pub fn new(config: GpConfig, n_in: usize, n_out: usize) -> Result<Self> {
        let front = Frontend::new(&config, n_in, n_out)?;
        let cap = config.capacity.unwrap_or(DEFAULT_CAPACITY);
        Self::check_memory(&config, cap, n_in, n_out)?;
        let hp = initial_hyperparameters(&config, &[], &[], 0, n_in)?;
        let outputs = (0..n_out).map(|_| ExactGp::new(hp.clone(), cap)).collect();
        Ok(Self {
            config,
            front,
            outputs,
            updates: 0,
            outliers: 0,
            scratch: Scratch::new(n_in + n_out),
        })
    }

    fn check_memory(config: &GpConfig, points: usize, n_in: usize, n_out: usize) -> Result<()> {
        check_memory(
            Model::Gpr,
            config,
            points,
            config.window.unwrap_or(DEFAULT_WINDOW),
            n_in,
            n_out,
            (DEFAULT_CAPACITY, DEFAULT_WINDOW),
        )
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
    /// The batch must have at most [`MAX_CAPACITY`] rows and its `N x N` factors must
    /// fit the memory budget (checked before anything is allocated); bad rows are
    /// errors naming the row. On error the model is unchanged.
    pub fn fit(&mut self, x: &DMatrix<f64>, y: &DMatrix<f64>) -> Result<FitReport> {
        let n = x.nrows();
        let (n_in, n_out) = (self.front.n_in, self.front.n_out);
        let cap = self.config.capacity.unwrap_or(0).max(n);
        if n > MAX_CAPACITY {
            return Err(GpError::InvalidData(format!(
                "the batch has {n} rows; an exact GP holds at most MAX_CAPACITY = {MAX_CAPACITY} points"
            )));
        }
        Self::check_memory(&self.config, cap, n_in, n_out)
            .map_err(|e| GpError::InvalidData(format!("a batch of {n} rows: {e}")))?;
        let (xs, res) = self.front.batch(x, y)?;
        let d = self.front.n_in;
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
            refused: 0,
            optimisations: reports,
        })
    }

    /// Appends one sample with the attached prior (zero without one); `O(N^2)`,
    /// allocation-free. Fails, leaving the model unchanged (bit for bit), on bad input
    /// (wrong lengths, NaN or infinite values, finite values above
    /// [`MAX_MAGNITUDE`](crate::limits::MAX_MAGNITUDE) in original or normalised units),
    /// when the capacity is exhausted, when the kernel matrix would become singular,
    /// when `alpha` would be non-finite or larger than
    /// [`MAX_STATE`](crate::limits::MAX_STATE) ([`GpError::NonFiniteUpdate`]), and, with
    /// [`GpConfig::outlier_gate`], for an outlier ([`GpError::Outlier`]; counted in
    /// [`GprStats::outliers`]).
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
        for j in 0..n_out {
            if let Err(e) = self.outputs[j].add(xs, r[j]) {
                for gp in &mut self.outputs[..j] {
                    gp.remove_last();
                }
                return Err(match e {
                    GpError::NonFiniteUpdate { field, .. } => {
                        GpError::NonFiniteUpdate { output: j, field }
                    }
                    e => e,
                });
            }
        }
        self.updates += 1;
        Ok(())
    }

    /// Predictive mean and latent variance of every output at `x` with the attached
    /// prior; `O(N^2)` per output, allocation-free. Add the noise variance of output `j`
    /// ([`Gpr::noise_variance`]) for the variance of a new observation. A result that
    /// would not be finite is an error ([`GpError::NonFiniteResult`]).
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
        })?;
        self.front.check_results(mean_out, var_out.as_deref())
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
            outliers: self.outliers,
        }
    }

    /// The model as JSON. Refuses ([`GpError::InvalidModel`], naming the field) a
    /// model that [`Gpr::from_json`] would refuse, e.g. one holding a non-finite number.
    pub fn to_json(&self) -> Result<String> {
        self.check(true)?;
        persist::to_json(self)
    }

    /// A model from JSON (re-attach the prior with [`Gpr::set_prior`]). The model is
    /// validated whole, its sizes against [`crate::limits`] (including the memory
    /// budget for all outputs) before the `N x N` factors are allocated: every array
    /// length consistent with `n_in`, `n_out` and the points, counts within the
    /// capacity, every number finite and within its bound, hyperparameters positive,
    /// the configuration valid, the saved factor `L` the Cholesky factor of
    /// `K + sn^2 I` of the points (to round-off, `O(N^3)`); the error
    /// ([`GpError::InvalidModel`]) names the field.
    pub fn from_json(s: &str) -> Result<Self> {
        let file: GprFile = persist::from_json(s)?;
        let cfg = &file.config;
        cfg.validate()
            .map_err(|e| invalid_model("config", e.to_string()))?;
        file.front.validate("front")?;
        let (n_in, n_out) = (file.front.n_in, file.front.n_out);
        if file.outputs.len() != n_out {
            return Err(invalid_model(
                "outputs",
                format!(
                    "has {} outputs, expected n_out = {n_out}",
                    file.outputs.len()
                ),
            ));
        }
        let cap = file.outputs.first().map_or(0, |o| o.capacity());
        if let Some(j) = file.outputs.iter().position(|o| o.capacity() != cap) {
            return Err(invalid_model(
                format!("outputs[{j}].capacity"),
                format!("differs from outputs[0].capacity = {cap}"),
            ));
        }
        Self::check_memory(cfg, cap, n_in, n_out)
            .map_err(|e| invalid_model("outputs[0].capacity", e.to_string()))?;
        let mut outputs = Vec::with_capacity(n_out);
        for (j, st) in file.outputs.into_iter().enumerate() {
            outputs.push(st.into_gp(&format!("outputs[{j}]"))?);
        }
        let mut m = Self {
            config: file.config,
            front: file.front,
            outputs,
            updates: file.updates,
            outliers: file.outliers,
            scratch: Scratch::default(),
        };
        m.check(false)?;
        m.restore();
        Ok(m)
    }

    /// Saves the model as JSON (refusing as [`Gpr::to_json`] does).
    pub fn save(&self, path: impl AsRef<Path>) -> Result<()> {
        persist::save_text(&self.to_json()?, path.as_ref())
    }

    /// Loads a model saved by [`Gpr::save`], validated as by [`Gpr::from_json`].
    pub fn load(path: impl AsRef<Path>) -> Result<Self> {
        Self::from_json(&persist::read_text(path.as_ref())?)
    }

    /// The checks of [`Gpr::from_json`] on a built model (`outputs`: also those of each
    /// output, which building them from a file has done).
    fn check(&self, outputs: bool) -> Result<()> {
        let cfg = &self.config;
        self.front.validate_with_config(cfg)?;
        crate::limits::check_counts(
            "",
            &[("updates", self.updates), ("outliers", self.outliers)],
        )?;
        let n_in = self.front.n_in;
        self.front.validate_against(cfg, self.outputs.len())?;
        let (len, cap) = (self.outputs[0].len(), self.outputs[0].capacity());
        for (j, gp) in self.outputs.iter().enumerate() {
            let path = format!("outputs[{j}]");
            if gp.len() != len || gp.capacity() != cap {
                return Err(invalid_model(
                    path,
                    format!(
                        "holds {} of {} points, outputs[0] {len} of {cap}",
                        gp.len(),
                        gp.capacity()
                    ),
                ));
            }
            check_hyperparameters(
                &format!("{path}.hyperparameters"),
                gp.hyperparameters(),
                n_in,
            )?;
            if outputs {
                gp.validate(&path)?;
            }
        }
        Ok(())
    }

    fn restore(&mut self) {
        let n = self.front.n_in + self.front.n_out;
        self.scratch.ensure(n);
    }
}
