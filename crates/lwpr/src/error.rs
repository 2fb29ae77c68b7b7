//! The error type of the LWPR crate.
//!
//! Every fallible function returns [`LwprError`]. A rejected call leaves the model exactly
//! as it was: inputs are validated before any state is touched.

use thiserror::Error;

/// Everything that can go wrong when configuring, training, querying or loading a model.
#[derive(Debug, Error)]
#[non_exhaustive]
pub enum LwprError {
    /// A vector argument has the wrong length.
    #[error("`{name}` has length {got}, expected {expected}")]
    WrongLength {
        /// Name of the argument (`x`, `y`, `out`, ...).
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
        /// Index of the offending element.
        index: usize,
        /// The offending value.
        value: f64,
    },
    /// An output dimension index is out of range.
    #[error("output dimension {dim} is out of range (the model has {n_out} outputs)")]
    NoSuchOutput {
        /// The requested output dimension.
        dim: usize,
        /// Number of outputs of the model.
        n_out: usize,
    },
    /// A receptive-field index is out of range.
    #[error("output {dim} has {len} receptive fields, there is no index {index}")]
    NoSuchReceptiveField {
        /// The output dimension.
        dim: usize,
        /// The requested index.
        index: usize,
        /// Number of receptive fields of that output.
        len: usize,
    },
    /// A configuration value is invalid; the message names the parameter.
    #[error("invalid LWPR configuration: {0}")]
    InvalidConfig(String),
    /// A saved model is inconsistent (wrong sizes, non-finite state, unknown format).
    #[error("invalid LWPR model data: {0}")]
    InvalidModel(String),
    /// JSON (de)serialisation failed.
    #[error("JSON: {0}")]
    Json(#[from] serde_json::Error),
    /// TOML parsing failed.
    #[error("TOML: {0}")]
    Toml(#[from] toml::de::Error),
    /// Reading or writing a file failed.
    #[error("I/O: {0}")]
    Io(#[from] std::io::Error),
}

/// Shorthand for `Result<T, LwprError>`.
pub type Result<T> = std::result::Result<T, LwprError>;

/// Checks that `v` has length `expected` and only finite entries.
pub(crate) fn check_vector(name: &'static str, v: &[f64], expected: usize) -> Result<()> {
    check_len(name, v.len(), expected)?;
    if let Some((index, &value)) = v.iter().enumerate().find(|(_, x)| !x.is_finite()) {
        return Err(LwprError::NonFinite { name, index, value });
    }
    Ok(())
}

/// Checks a length only (for output buffers, whose contents are overwritten).
pub(crate) fn check_len(name: &'static str, got: usize, expected: usize) -> Result<()> {
    if got == expected {
        Ok(())
    } else {
        Err(LwprError::WrongLength {
            name,
            got,
            expected,
        })
    }
}
