//! The error type of the GP crate.
//!
//! Every fallible function returns [`GpError`]. Input errors are detected before any
//! state is touched, so a rejected call leaves the model exactly as it was.

use thiserror::Error;

/// Everything that can go wrong when configuring, training or querying a GP model.
#[derive(Debug, Clone, PartialEq, Error)]
#[non_exhaustive]
pub enum GpError {
    /// A vector argument has the wrong length.
    #[error("`{name}` has length {got}, expected {expected}")]
    WrongLength {
        /// Name of the argument (`x`, `y`, `mean_out`, ...).
        name: &'static str,
        /// The length that was given.
        got: usize,
        /// The length the model requires.
        expected: usize,
    },
    /// An input value is NaN or infinite.
    #[error("`{name}[{index}]` is not finite ({value})")]
    NonFinite {
        /// Name of the argument.
        name: &'static str,
        /// Index of the first non-finite entry.
        index: usize,
        /// The offending value.
        value: f64,
    },
    /// A configuration value is invalid.
    #[error("invalid configuration `{field}`: {reason}")]
    InvalidConfig {
        /// The configuration key, e.g. `capacity`.
        field: &'static str,
        /// What is wrong with it.
        reason: String,
    },
    /// A training batch is unusable (empty, mismatched rows, ...).
    #[error("invalid training data: {0}")]
    InvalidData(String),
    /// A matrix that must be positive definite is not (numerically).
    #[error("{0} is not positive definite")]
    NotPositiveDefinite(&'static str),
    /// A fixed capacity (training points of an exact GP, ...) is exhausted.
    #[error("capacity of {capacity} {what} is exhausted")]
    CapacityExhausted {
        /// What is counted (`training points`, ...).
        what: &'static str,
        /// The capacity fixed at construction.
        capacity: usize,
    },
    /// The model has not been trained yet and cannot do what was asked.
    #[error("the model is not trained: {0}")]
    NotTrained(&'static str),
    /// Serialisation or deserialisation failed.
    #[error("serialisation: {0}")]
    Serde(String),
    /// Reading or writing a file failed.
    #[error("i/o on `{path}`: {reason}")]
    Io {
        /// The file.
        path: String,
        /// The operating system's message.
        reason: String,
    },
}

/// `Result` with [`GpError`].
pub type Result<T> = std::result::Result<T, GpError>;

/// Checks that `v` has length `expected` and only finite entries.
pub(crate) fn check_vector(name: &'static str, v: &[f64], expected: usize) -> Result<()> {
    check_len(name, v.len(), expected)?;
    check_finite(name, v)
}

/// Checks a length.
pub(crate) fn check_len(name: &'static str, got: usize, expected: usize) -> Result<()> {
    if got != expected {
        return Err(GpError::WrongLength {
            name,
            got,
            expected,
        });
    }
    Ok(())
}

/// Checks that every entry of `v` is finite.
pub(crate) fn check_finite(name: &'static str, v: &[f64]) -> Result<()> {
    match v.iter().position(|a| !a.is_finite()) {
        Some(index) => Err(GpError::NonFinite {
            name,
            index,
            value: v[index],
        }),
        None => Ok(()),
    }
}
