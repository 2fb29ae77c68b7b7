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
    /// Whether the learner's capacity was reached during training (`None`: the learner
    /// has no capacity that training can fill). Reported as `capacity_reached`.
    fn capacity_reached(&self) -> Option<bool> {
        None
    }
    /// Warnings about the trained model (one line each, without a prefix), printed by
    /// `invdyn fit` on stderr and listed in the report.
    fn warnings(&self) -> Vec<String> {
        Vec::new()
    }
    /// The trained model as JSON (what `--save` writes).
    fn to_json(&self) -> Result<String, FitError>;
    /// Where the model holds its first non-finite number, and the number, if anywhere
    /// (see [`super::finite::first_non_finite`]).
    fn first_non_finite(&self) -> Option<(String, f64)>;
    /// Saves the trained model as JSON, atomically (a temporary file in the same folder,
    /// renamed when complete). A model holding a NaN or an infinity is refused, naming
    /// the field: JSON would write `null`, which no loader accepts.
    fn save(&self, path: &Path) -> Result<(), FitError> {
        if let Some((field, value)) = self.first_non_finite() {
            return Err(FitError::NonFinite(format!(
                "refusing to save the {} model to {}: `{field}` is {value}",
                self.name(),
                path.display()
            )));
        }
        let text = self.to_json()?;
        crate::atomic::write(path, text.as_bytes()).map_err(|e| FitError::Save {
            path: path.display().to_string(),
            message: e.to_string(),
        })
    }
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
    targets: Vec<String>,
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
        Ok(Self {
            model,
            targets: data.target_names.clone(),
        })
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
    fn capacity_reached(&self) -> Option<bool> {
        Some(self.model.stats().capacity_reached)
    }
    fn warnings(&self) -> Vec<String> {
        let stats = self.model.stats();
        let full = stats.outputs_at_capacity();
        if full.is_empty() {
            return Vec::new();
        }
        let names: Vec<&str> = full.iter().map(|&d| self.targets[d].as_str()).collect();
        let cfg = self.model.config();
        // bytes of one more slot of one output
        let with_cap = |max_rfs| {
            invdyn_lwpr::LwprConfig {
                max_rfs,
                ..cfg.clone()
            }
            .model_bytes(self.model.n_in(), 1)
        };
        let bytes = with_cap(2).zip(with_cap(1)).map(|(two, one)| two - one);
        let policy = match cfg.pool_full {
            invdyn_lwpr::PoolFullPolicy::Skip => "skip",
            invdyn_lwpr::PoolFullPolicy::ReplaceWeakest => "replace_weakest",
        };
        vec![format!(
            "lwpr: the receptive-field capacity max_rfs = {} was reached for {} of {} \
             target(s) ({}); {} new receptive field(s) were due when the pool was full \
             ({} refused, {} replaced; pool_full = \"{}\"), so those regions are learned \
             poorly. Raise `max_rfs` in the configuration{}.",
            stats.max_rfs,
            full.len(),
            self.targets.len(),
            names.join(", "),
            stats.capacity_misses,
            stats.outputs.iter().map(|o| o.refused).sum::<u64>(),
            stats.outputs.iter().map(|o| o.replaced).sum::<u64>(),
            policy,
            bytes.map_or_else(String::new, |b| format!(
                " (each receptive field takes {b} bytes per output)"
            ))
        )]
    }
    fn to_json(&self) -> Result<String, FitError> {
        self.model.to_json().map_err(lwpr_err)
    }
    fn first_non_finite(&self) -> Option<(String, f64)> {
        super::finite::first_non_finite(&self.model)
    }
}
