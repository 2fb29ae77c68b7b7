//! The figures of a fit and how they are printed.

use serde::Serialize;
use serde_json::Value;

/// One target's score.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TargetScore {
    /// Column name.
    pub name: String,
    /// MSE / population variance of the test column.
    pub nmse: f64,
    /// Mean squared error.
    pub mse: f64,
}

/// Everything `invdyn fit` reports (`--json` prints exactly this object).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FitReport {
    /// Learner name.
    pub model: &'static str,
    /// Per-target scores.
    pub targets: Vec<TargetScore>,
    /// Mean of the targets' nMSE.
    pub mean_nmse: f64,
    /// Wall time of training, s.
    pub train_s: f64,
    /// Median time of one update, us.
    pub update_us: f64,
    /// Median time of one prediction, us.
    pub predict_us: f64,
    /// Model size.
    pub size: Value,
    /// Updates performed.
    pub train_samples: usize,
    /// Test rows.
    pub test_samples: usize,
    /// Whether the learner's capacity was reached during training (LWPR: some output's
    /// receptive-field pool reached `max_rfs`); absent for learners without one.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub capacity_reached: Option<bool>,
    /// Warnings about the trained model (e.g. a full LWPR pool), also printed on stderr.
    pub warnings: Vec<String>,
}

impl FitReport {
    /// Assembles a report.
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        model: &'static str,
        targets: Vec<TargetScore>,
        train_s: f64,
        update_us: f64,
        predict_us: f64,
        size: Value,
        train_samples: usize,
        test_samples: usize,
    ) -> Self {
        let mean_nmse = targets.iter().map(|t| t.nmse).sum::<f64>() / targets.len().max(1) as f64;
        Self {
            model,
            targets,
            mean_nmse,
            train_s,
            update_us,
            predict_us,
            size,
            train_samples,
            test_samples,
            capacity_reached: None,
            warnings: Vec::new(),
        }
    }

    /// The report with the learner's capacity flag and warnings.
    pub fn with_learner_notes(
        mut self,
        capacity_reached: Option<bool>,
        warnings: Vec<String>,
    ) -> Self {
        self.capacity_reached = capacity_reached;
        self.warnings = warnings;
        self
    }

    /// The human-readable form.
    pub fn to_text(&self) -> String {
        let mut s = format!("model: {}\n", self.model);
        s.push_str(&format!("{:<16} {:>12}\n", "target", "nMSE"));
        for t in &self.targets {
            s.push_str(&format!("{:<16} {:>12.6}\n", t.name, t.nmse));
        }
        s.push_str(&format!("{:<16} {:>12.6}\n", "mean", self.mean_nmse));
        s.push_str(&format!(
            "training: {} updates in {:.3} s; median update {:.2} us, median predict {:.2} us ({} test rows)\n",
            self.train_samples, self.train_s, self.update_us, self.predict_us, self.test_samples
        ));
        s.push_str(&format!("size: {}\n", self.size));
        if let Some(full) = self.capacity_reached {
            s.push_str(&format!(
                "capacity reached: {}\n",
                if full { "yes" } else { "no" }
            ));
        }
        s
    }
}
