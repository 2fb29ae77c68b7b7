//! Exact GP regression for `n_out` outputs: one [`ExactGp`] per output, each with its
//! own hyperparameters, on normalised inputs, with an optional prior mean (thesis 5.3).

use nalgebra::DMatrix;
use serde::{Deserialize, Serialize};

use crate::config::GpConfig;
use crate::error::{GpError, Result, invalid_model};
use crate::exact::{ExactGp, ExactGpState};
use crate::frontend::Frontend;
use crate::init::initial_hyperparameters;
use crate::kernel::Hyperparameters;
use crate::limits::{MAX_CAPACITY, Model, check_memory};
use crate::multi::{MultiOutput, OutputGp};
use crate::online::check_hyperparameters;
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
pub type Gpr = MultiOutput<ExactGp>;

/// What a [`Gpr`] holds besides its outputs.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct GprShared {
    /// Single-point updates since construction.
    updates: u64,
}

/// The memory check of a GPR holding `points` points.
fn check_points(config: &GpConfig, points: usize, n_in: usize, n_out: usize) -> Result<()> {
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

impl OutputGp for ExactGp {
    type Shared = GprShared;
    type Saved = ExactGpState;

    fn fresh(config: &GpConfig, hp: Hyperparameters, _j: usize, _n_out: usize) -> Self {
        ExactGp::new(hp, config.capacity.unwrap_or(DEFAULT_CAPACITY))
    }

    fn fresh_shared(_: &GpConfig, _: &[Self]) -> GprShared {
        GprShared { updates: 0 }
    }

    /// For the `capacity x capacity` factor of every output.
    fn check_memory(config: &GpConfig, n_in: usize, n_out: usize) -> Result<()> {
        check_points(
            config,
            config.capacity.unwrap_or(DEFAULT_CAPACITY),
            n_in,
            n_out,
        )
    }

    fn hyperparameters(&self) -> &Hyperparameters {
        ExactGp::hyperparameters(self)
    }

    fn predict_mean(&self, x: &[f64]) -> f64 {
        ExactGp::predict_mean(self, x)
    }

    fn predict(&self, x: &[f64]) -> (f64, f64) {
        ExactGp::predict(self, x)
    }

    fn check_room(outputs: &[Self]) -> Result<()> {
        match outputs.iter().find(|g| g.len() == g.capacity()) {
            Some(gp) => Err(GpError::CapacityExhausted {
                what: "training points",
                capacity: gp.capacity(),
            }),
            None => Ok(()),
        }
    }

    /// Nothing to plan: [`ExactGp::add`] checks before it changes anything.
    fn prepare(&mut self, _: usize, _: &[f64], _: f64) -> Result<()> {
        Ok(())
    }

    fn commit(&mut self, output: usize, x: &[f64], r: f64) -> Result<()> {
        self.add(x, r).map_err(|e| match e {
            GpError::NonFiniteUpdate { field, .. } => GpError::NonFiniteUpdate { output, field },
            e => e,
        })
    }

    fn rollback(&mut self) {
        self.remove_last()
    }

    fn committed(shared: &mut GprShared) {
        shared.updates += 1;
    }

    fn counts(shared: &GprShared) -> Vec<(&'static str, u64)> {
        vec![("updates", shared.updates)]
    }

    /// Checks sizes against the memory budget for all outputs before the `N x N`
    /// factors are allocated.
    fn build(cfg: &GpConfig, front: &Frontend, saved: Vec<ExactGpState>) -> Result<Vec<Self>> {
        cfg.validate()
            .map_err(|e| invalid_model("config", e.to_string()))?;
        front.validate("front")?;
        let (n_in, n_out) = (front.n_in, front.n_out);
        if saved.len() != n_out {
            return Err(invalid_model(
                "outputs",
                format!("has {} outputs, expected n_out = {n_out}", saved.len()),
            ));
        }
        let cap = saved.first().map_or(0, |o| o.capacity());
        if let Some(j) = saved.iter().position(|o| o.capacity() != cap) {
            return Err(invalid_model(
                format!("outputs[{j}].capacity"),
                format!("differs from outputs[0].capacity = {cap}"),
            ));
        }
        check_points(cfg, cap, n_in, n_out)
            .map_err(|e| invalid_model("outputs[0].capacity", e.to_string()))?;
        let mut outputs = Vec::with_capacity(n_out);
        for (j, st) in saved.into_iter().enumerate() {
            outputs.push(st.into_gp(&format!("outputs[{j}]"))?);
        }
        Ok(outputs)
    }

    /// `built`: each output was validated as it was built.
    fn validate(m: &Gpr, built: bool) -> Result<()> {
        let n_in = m.front.n_in;
        m.front.validate_against(&m.config, m.outputs.len())?;
        let (len, cap) = (m.outputs[0].len(), m.outputs[0].capacity());
        for (j, gp) in m.outputs.iter().enumerate() {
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
            if !built {
                gp.validate(&path)?;
            }
        }
        Ok(())
    }
}

impl MultiOutput<ExactGp> {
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
        check_points(&self.config, cap, n_in, n_out)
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

    /// Statistics.
    pub fn stats(&self) -> GprStats {
        GprStats {
            points: self.outputs[0].len(),
            capacity: self.outputs[0].capacity(),
            updates: self.shared.updates,
            outliers: self.outliers,
        }
    }
}
