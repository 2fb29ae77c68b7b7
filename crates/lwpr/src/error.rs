//! The error type of the LWPR crate.
//!
//! Every fallible function returns [`LwprError`]. A rejected call leaves the model exactly
//! as it was: inputs are validated before any state is touched, and an update that
//! would make a model quantity non-finite is rolled back ([`LwprError::NonFiniteUpdate`]).
//! The variants raised by `update`, `query` and `predict*` carry no heap data, so that
//! a refusal allocates nothing either.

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
    /// A finite input or output value is too large in magnitude to be learned safely
    /// (see [`MAX_MAGNITUDE`](crate::limits::MAX_MAGNITUDE)); nothing was changed.
    #[error(
        "`{name}[{index}]` = {value:e} is too large: update and query take |{name}| <= {limit:e} \
         and |{name} / {norm}| <= {limit:e} (MAX_MAGNITUDE)"
    )]
    TooLarge {
        /// Name of the argument (`x` or `y`).
        name: &'static str,
        /// Index of the offending element.
        index: usize,
        /// The offending value, in original units.
        value: f64,
        /// The normalisation it is divided by (`norm_in` or `norm_out`).
        norm: &'static str,
        /// The limit ([`MAX_MAGNITUDE`](crate::limits::MAX_MAGNITUDE)).
        limit: f64,
    },
    /// A sample would have made a quantity of a receptive field non-finite (an
    /// overflow); the update was rolled back and the model is unchanged.
    #[error(
        "the sample would make `{field}` of a receptive field of output {output} non-finite; \
         it was refused and the model is unchanged"
    )]
    NonFiniteUpdate {
        /// Output dimension whose receptive field overflowed.
        output: usize,
        /// The quantity (a field name of the saved model, e.g. `SSs2`, or `prediction`).
        field: &'static str,
    },
    /// A result would not be finite (a prediction, its confidence or Jacobian, or the
    /// model's input statistics); nothing was changed.
    #[error(
        "`{name}[{index}]` = {value} is not finite: the model cannot give a finite result here"
    )]
    NonFiniteResult {
        /// Name of the result (`y`, `conf`, `jac`, `input_var`, ...).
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

/// A number for a message: plain for moderate magnitudes, else in exponent notation
/// (Rust's `Display` would write all 320 digits of `1e-320`).
pub(crate) fn fmt_num(v: f64) -> String {
    let a = v.abs();
    if v == 0.0 || !v.is_finite() || (1e-5..1e16).contains(&a) {
        format!("{v}")
    } else {
        format!("{v:e}")
    }
}

/// The first non-finite entry of `v`, as an error naming `name`.
pub(crate) fn check_result(name: &'static str, v: &[f64]) -> Result<()> {
    if all_finite(v) {
        return Ok(());
    }
    let (index, &value) = v
        .iter()
        .enumerate()
        .find(|(_, x)| !x.is_finite())
        .unwrap_or((0, &f64::NAN));
    Err(LwprError::NonFiniteResult { name, index, value })
}

/// Whether every entry of `v` is finite.
#[inline]
pub(crate) fn all_finite(v: &[f64]) -> bool {
    !any_non_finite(v)
}

/// Whether some entry of `v` is NaN or infinite: its exponent bits are all ones. An
/// integer OR-reduction, which the compiler vectorises (branch-free).
#[inline]
pub(crate) fn any_non_finite(v: &[f64]) -> bool {
    const EXP: u64 = 0x7ff0_0000_0000_0000;
    let mut bad = false;
    for x in v {
        bad |= x.to_bits() & EXP == EXP;
    }
    bad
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
