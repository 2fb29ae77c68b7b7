//! The error type of the controller crate.

use invdyn_dynamics::DynamicsError;
use thiserror::Error;

/// What can go wrong when configuring or running a controller.
#[derive(Debug, Clone, PartialEq, Error)]
#[non_exhaustive]
pub enum ControlError {
    /// The dynamics crate refused an input.
    #[error(transparent)]
    Dynamics(#[from] DynamicsError),
    /// A setting is invalid.
    #[error("invalid setting `{field}`: {reason}")]
    InvalidConfig {
        /// The setting.
        field: String,
        /// What is wrong.
        reason: String,
    },
    /// A learner failed (its own error, as text).
    #[error("learner `{learner}`: {message}")]
    Learner {
        /// Which learner.
        learner: &'static str,
        /// Its message.
        message: String,
    },
    /// A learner refused a training sample and is unchanged (the sample, or the model
    /// quantities it would produce, were not finite, or it was gated as an outlier). The
    /// controller counts it (`Counters::refused`) and goes on.
    #[error("learner `{learner}` refused a sample: {reason}")]
    Refused {
        /// Which learner.
        learner: &'static str,
        /// Why.
        reason: &'static str,
    },
    /// An input of a tick has the wrong length or is not finite.
    #[error("tick input `{name}`: {reason}")]
    BadInput {
        /// Which input.
        name: &'static str,
        /// What is wrong.
        reason: &'static str,
    },
}

/// Shorthand for `Result<T, ControlError>`.
pub type Result<T> = std::result::Result<T, ControlError>;

pub(crate) fn invalid(field: impl Into<String>, reason: impl Into<String>) -> ControlError {
    ControlError::InvalidConfig {
        field: field.into(),
        reason: reason.into(),
    }
}

/// Checks a tick input without allocating.
#[inline]
pub(crate) fn check_input(name: &'static str, v: &[f64], n: usize) -> Result<()> {
    if v.len() != n {
        return Err(ControlError::BadInput {
            name,
            reason: "wrong length",
        });
    }
    if v.iter().any(|x| !x.is_finite()) {
        return Err(ControlError::BadInput {
            name,
            reason: "not finite",
        });
    }
    Ok(())
}
