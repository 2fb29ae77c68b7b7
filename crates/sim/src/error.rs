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
    /// A step would have made the simulated state non-finite (the integrator diverged,
    /// or the command or state is so large that the dynamics overflowed). The plant keeps
    /// the state it had before the step.
    #[error(
        "simulation diverged in the step from t = {t} s: `{state}[{joint}]` would be {value}; \
         the plant keeps its state before the step (reduce the step, add sub-steps or bound \
         the command)"
    )]
    Diverged {
        /// Time at the start of the failed step, s.
        t: f64,
        /// First non-finite joint.
        joint: usize,
        /// Which quantity became non-finite: `q`, `qd`, `qdd` (the acceleration), or
        /// `tau` (the joint torque: command minus friction, or the motor torque).
        state: &'static str,
        /// The non-finite value.
        value: f64,
    },
    /// Writing or reading a log failed.
    #[error("log: {0}")]
    Log(String),
}

/// Shorthand for `Result<T, SimError>`.
pub type Result<T> = std::result::Result<T, SimError>;

/// A number as error messages show it: as Rust prints it for ordinary magnitudes, in
/// exponent form for very large or very small ones (`1e308`, not 309 digits).
#[derive(Debug, Clone, Copy)]
pub(crate) struct Num(pub f64);

impl std::fmt::Display for Num {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let a = self.0.abs();
        if self.0.is_finite() && a != 0.0 && !(1e-4..1e6).contains(&a) {
            write!(f, "{:e}", self.0)
        } else {
            write!(f, "{}", self.0)
        }
    }
}

pub(crate) fn invalid(field: impl Into<String>, reason: impl Into<String>) -> SimError {
    SimError::InvalidConfig {
        field: field.into(),
        reason: reason.into(),
    }
}

/// Checks a strictly positive, finite setting.
pub(crate) fn positive(field: &str, v: f64) -> Result<()> {
    if !(v.is_finite() && v > 0.0) {
        return Err(invalid(
            field,
            format!("must be finite and > 0, got {}", Num(v)),
        ));
    }
    Ok(())
}

/// Checks a finite setting in `[min, max]`; `bound` names the documented limit.
pub(crate) fn in_range(field: &str, v: f64, min: f64, max: f64, bound: &str) -> Result<()> {
    if !(v.is_finite() && v >= min && v <= max) {
        return Err(invalid(
            field,
            format!(
                "must be finite and in [{min:e}, {max:e}] ({bound}), got {}",
                Num(v)
            ),
        ));
    }
    Ok(())
}

/// Checks a control period against [`crate::limits::MIN_DT`] and `MAX_DT`.
pub(crate) fn check_dt(field: &str, dt: f64) -> Result<()> {
    use crate::limits::{MAX_DT, MIN_DT};
    in_range(field, dt, MIN_DT, MAX_DT, "MIN_DT, MAX_DT")
}
