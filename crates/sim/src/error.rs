//! The error type of the simulator crate.

use invdyn_dynamics::DynamicsError;
use thiserror::Error;

/// Everything that can go wrong when configuring or running a simulation.
#[derive(Debug, Clone, PartialEq, Error)]
#[non_exhaustive]
pub enum SimError {
    /// The dynamics crate refused an input (wrong length, NaN, singular mass matrix, ...).
    #[error(transparent)]
    Dynamics(#[from] DynamicsError),
    /// A configuration value is invalid.
    #[error("invalid setting `{field}`: {reason}")]
    InvalidConfig {
        /// The setting, e.g. `dt` or `sensors.cutoff_hz`.
        field: String,
        /// What is wrong with it.
        reason: String,
    },
    /// A task-space point cannot be reached by inverse kinematics.
    #[error("trajectory point {index} (t = {t:.3} s) at {target:?} is unreachable: {source}")]
    Unreachable {
        /// Sample index.
        index: usize,
        /// Time of the sample, s.
        t: f64,
        /// Target position (m).
        target: [f64; 3],
        /// The IK failure.
        source: DynamicsError,
    },
    /// A trajectory leaves the joint limits.
    #[error(
        "trajectory sample {index} (t = {t:.3} s): joint {joint} = {value} is outside [{lower}, {upper}]"
    )]
    OutsideLimits {
        /// Sample index.
        index: usize,
        /// Time of the sample, s.
        t: f64,
        /// Joint index (0-based).
        joint: usize,
        /// The offending value.
        value: f64,
        /// Lower limit.
        lower: f64,
        /// Upper limit.
        upper: f64,
    },
    /// The simulated state became non-finite (the integrator diverged).
    #[error(
        "simulation diverged at t = {t} s (joint {joint} is not finite); reduce the step or add sub-steps"
    )]
    Diverged {
        /// Time, s.
        t: f64,
        /// First non-finite joint.
        joint: usize,
    },
    /// Writing or reading a log failed.
    #[error("log: {0}")]
    Log(String),
}

/// Shorthand for `Result<T, SimError>`.
pub type Result<T> = std::result::Result<T, SimError>;

pub(crate) fn invalid(field: impl Into<String>, reason: impl Into<String>) -> SimError {
    SimError::InvalidConfig {
        field: field.into(),
        reason: reason.into(),
    }
}

/// Checks a strictly positive, finite setting.
pub(crate) fn positive(field: &str, v: f64) -> Result<()> {
    if !(v.is_finite() && v > 0.0) {
        return Err(invalid(field, format!("must be finite and > 0, got {v}")));
    }
    Ok(())
}
