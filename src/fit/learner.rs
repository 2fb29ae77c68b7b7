//! The learners `invdyn fit` can train, behind one interface.

use std::path::Path;

use serde_json::{Value, json};

use super::FitError;
use super::data::Split;

/// Which learner to fit.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum ModelKind {
    /// Locally Weighted Projection Regression (invdyn-lwpr), online.
    Lwpr,
    /// Sparse online Gaussian process (invdyn-sogp), online with hyperparameter learning.
    Sogp,
    /// Sparse pseudo-input GP (FITC), batch.
    Spgp,
    /// Exact Gaussian process regression, batch.
    Gpr,
    /// Ordinary least squares with intercept, batch: the baseline.
    Linear,
}

/// A learner as `invdyn fit` drives it.
pub trait FitModel {
    /// The model's name in reports.
    fn name(&self) -> &'static str;
    /// Called once before the first update (batch learners may prepare here).
    fn begin_training(&mut self, _data: &Split) -> Result<(), FitError> {
        Ok(())
    }
    /// Learns one sample.
    fn update(&mut self, x: &[f64], y: &[f64]) -> Result<(), FitError>;
    /// Called once after the last update (batch learners fit here).
    fn end_training(&mut self) -> Result<(), FitError> {
        Ok(())
    }
    /// For batch learners: the fit time per training row, us, reported instead of the
    /// median of the (trivial) `update` calls.
    fn update_us_override(&self) -> Option<f64> {
        None
    }
    /// Predicts the targets of `x`.
    fn predict(&mut self, x: &[f64], y: &mut [f64]) -> Result<(), FitError>;
    /// Model size for the report.
    fn size(&self) -> Value;
    /// Saves the trained model as JSON.
    fn save(&self, path: &Path) -> Result<(), FitError>;
}

/// Builds the requested learner from its configuration file (or defaults).
pub fn build(
    kind: ModelKind,
    config: Option<&Path>,
    data: &Split,
    _seed: u64,
) -> Result<Box<dyn FitModel>, FitError> {
    match kind {
        ModelKind::Lwpr => Ok(Box::new(LwprFit::new(config, data)?)),
        ModelKind::Sogp | ModelKind::Spgp | ModelKind::Gpr => {
            Ok(Box::new(super::gp::GpFit::new(kind, config, data)?))
        }
        ModelKind::Linear => {
            if config.is_some() {
                return Err(FitError::Config(
                    "the linear model takes no configuration".into(),
                ));
            }
            Ok(Box::new(super::linear::LinearFit::new(data)))
        }
    }
}

fn lwpr_err(e: invdyn_lwpr::LwprError) -> FitError {
    FitError::Learner {
        model: "lwpr",
        message: e.to_string(),
    }
}

/// LWPR for `invdyn fit`.
pub struct LwprFit {
    model: invdyn_lwpr::Lwpr,
}

impl LwprFit {
    /// Reads the configuration (reference parameter names), resolves `"std"`
    /// normalisation from the training columns and builds the model.
    pub fn new(config: Option<&Path>, data: &Split) -> Result<Self, FitError> {
        let mut cfg = match config {
            Some(p) => invdyn_lwpr::LwprConfig::from_toml_file(p)
                .map_err(|e| FitError::Config(e.to_string()))?,
            None => invdyn_lwpr::LwprConfig::default(),
        };
        if cfg.needs_std() {
            cfg.resolve_std(&data.input_std(), &data.target_std());
        }
        let model = invdyn_lwpr::Lwpr::new(cfg, data.input_names.len(), data.target_names.len())
            .map_err(|e| FitError::Config(e.to_string()))?;
        Ok(Self { model })
    }
}

impl FitModel for LwprFit {
    fn name(&self) -> &'static str {
        "lwpr"
    }
    fn update(&mut self, x: &[f64], y: &[f64]) -> Result<(), FitError> {
        self.model.update(x, y).map(|_| ()).map_err(lwpr_err)
    }
    fn predict(&mut self, x: &[f64], y: &mut [f64]) -> Result<(), FitError> {
        self.model.predict(x, y).map_err(lwpr_err)
    }
    fn size(&self) -> Value {
        json!({ "unit": "receptive fields per output", "per_output": self.model.rfs_per_output() })
    }
    fn save(&self, path: &Path) -> Result<(), FitError> {
        self.model.save(path).map_err(lwpr_err)
    }
}
