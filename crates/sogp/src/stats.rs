//! Reports of hyperparameter optimisations.

use serde::{Deserialize, Serialize};

use crate::ncg::NcgStatus;

/// The outcome of one hyperparameter optimisation (one output).
///
/// (Values that could not be evaluated are reported as `f64::MAX`.)
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct OptimiseReport {
    /// Objective (negative log likelihood) at the start (`f64::MAX` if it could not be
    /// evaluated: reports hold finite numbers only, so that models stay savable).
    pub initial_nlml: f64,
    /// Objective at the accepted hyperparameters (`f64::MAX` if none could be evaluated).
    pub final_nlml: f64,
    /// NCG iterations.
    pub iterations: usize,
    /// Objective evaluations.
    pub evaluations: usize,
    /// Why NCG stopped.
    pub status: NcgStatus,
    /// Points the objective was evaluated on.
    pub points: usize,
}

/// The outcome of a batch `fit`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FitReport {
    /// Training samples in the batch.
    pub samples: usize,
    /// Samples skipped because their update would have overflowed (SOGP, which streams
    /// the batch; 0 for the batch learners, which fail instead).
    #[serde(default)]
    pub refused: usize,
    /// Per output, the hyperparameter optimisation (`None` if `optimise = false`).
    pub optimisations: Vec<Option<OptimiseReport>>,
}

/// `v`, or `f64::MAX` if it is not finite (for reports).
pub(crate) fn finite_or_max(v: f64) -> f64 {
    if v.is_finite() { v } else { f64::MAX }
}
