//! Reports of hyperparameter optimisations.

use serde::{Deserialize, Serialize};

use crate::ncg::NcgStatus;

/// The outcome of one hyperparameter optimisation (one output).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct OptimiseReport {
    /// Objective (negative log likelihood) at the start.
    pub initial_nlml: f64,
    /// Objective at the accepted hyperparameters.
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
    /// Per output, the hyperparameter optimisation (`None` if `optimise = false`).
    pub optimisations: Vec<Option<OptimiseReport>>,
}
