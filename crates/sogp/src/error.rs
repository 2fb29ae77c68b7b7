//! The error type of the GP crate.
//!
//! Every fallible function returns [`GpError`]. Input errors are detected before any
//! state is touched, and an update that would make a model quantity non-finite is
//! refused before it is committed (or rolled back from preallocated storage), so a
//! rejected call leaves the model exactly as it was. The variants `update`, `predict*`
//! and `learn_step` can return carry no heap data, so that a refusal allocates nothing
//! either ([`GpError::refusal_reason`] tells a refused sample from a caller's error).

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
    /// A finite input or target is too large in magnitude to be learned safely, in
    /// original units or after normalisation and subtraction of the prior mean (see
    /// [`MAX_MAGNITUDE`](crate::limits::MAX_MAGNITUDE)); the sample was refused and the
    /// model is unchanged.
    #[error(
        "`{name}[{index}]` = {value:e} is too large to learn: its value and its normalised \
         value ({normalised:e}) must be at most {limit:e} in magnitude (MAX_MAGNITUDE); the \
         sample was refused and the model is unchanged"
    )]
    TooLarge {
        /// Name of the argument (`x` or `y`).
        name: &'static str,
        /// Index of the offending element.
        index: usize,
        /// The offending value, in original units.
        value: f64,
        /// What the model would learn: `x / norm_in` or `(y - m(x)) / norm_out`.
        normalised: f64,
        /// The limit ([`MAX_MAGNITUDE`](crate::limits::MAX_MAGNITUDE)).
        limit: f64,
    },
    /// A finite sample would have made a quantity of the model non-finite or larger than
    /// [`MAX_STATE`](crate::limits::MAX_STATE) (an overflow, or a numerical breakdown);
    /// it was refused and the model is unchanged.
    #[error(
        "the sample would make `{field}` of output {output} non-finite or larger than \
         MAX_STATE; it was refused and the model is unchanged"
    )]
    NonFiniteUpdate {
        /// Output whose GP would have overflowed.
        output: usize,
        /// The quantity (a field name of the saved model, e.g. `alpha`, `c`, `w`).
        field: &'static str,
    },
    /// A prediction would not be finite (e.g. a prior mean near `f64::MAX` plus the GP's
    /// correction); the contents of the output buffers are then unspecified.
    #[error(
        "`{name}[{index}]` = {value} is not finite: the model cannot give a finite result here"
    )]
    NonFiniteResult {
        /// Name of the result (`mean_out`, `var_out`).
        name: &'static str,
        /// Index of the offending element.
        index: usize,
        /// The offending value.
        value: f64,
    },
    /// The outlier gate ([`GpConfig::outlier_gate`](crate::GpConfig::outlier_gate))
    /// refused the sample: its standardised residual `|y - mean| / sqrt(var + sn^2)` in
    /// output `output` exceeds the configured limit. The model is unchanged except for
    /// the count of outliers in its statistics.
    #[error(
        "outlier: the standardised residual of output {output} is {score:e}, above \
         outlier_gate = {limit}; the sample was refused"
    )]
    Outlier {
        /// The output with the largest standardised residual above the gate.
        output: usize,
        /// Its standardised residual.
        score: f64,
        /// The gate (`outlier_gate`).
        limit: f64,
    },
    /// A saved model is inconsistent or out of range (a wrong array length, a
    /// non-finite number, a matrix that is not positive definite, ...).
    #[error("invalid saved model: `{field}`: {reason}")]
    InvalidModel {
        /// The field, as a path into the saved JSON (e.g. `outputs[0].c`).
        field: String,
        /// What is wrong with it.
        reason: String,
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

impl GpError {
    /// For an error from `update` / `update_with_prior`: `Some(reason)` if the sample was
    /// refused and the model is unchanged (non-finite or too large values, an update that
    /// would overflow, an outlier, an exhausted or singular exact GP); `None` for a
    /// caller's mistake (wrong lengths) and for errors of other calls. Allocation-free.
    pub fn refusal_reason(&self) -> Option<&'static str> {
        match self {
            GpError::NonFinite { .. } => Some("a value is not finite"),
            GpError::TooLarge { .. } => Some("a value is too large (MAX_MAGNITUDE)"),
            GpError::NonFiniteUpdate { .. } => Some("the update would not be finite"),
            GpError::Outlier { .. } => Some("outlier (outlier_gate)"),
            GpError::CapacityExhausted { .. } => Some("the capacity is exhausted"),
            GpError::NotPositiveDefinite(_) => Some("the kernel matrix would be singular"),
            _ => None,
        }
    }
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

/// An [`GpError::InvalidModel`] for `field`.
pub(crate) fn invalid_model(field: impl Into<String>, reason: impl Into<String>) -> GpError {
    GpError::InvalidModel {
        field: field.into(),
        reason: reason.into(),
    }
}

/// Whether every entry of `v` is finite (branch-free: `v * 0` is 0 for a finite `v` and
/// NaN otherwise).
#[inline]
pub(crate) fn all_finite(v: &[f64]) -> bool {
    let mut acc = [0.0f64; 4];
    let mut chunks = v.chunks_exact(4);
    for c in &mut chunks {
        acc[0] += c[0] * 0.0;
        acc[1] += c[1] * 0.0;
        acc[2] += c[2] * 0.0;
        acc[3] += c[3] * 0.0;
    }
    for (a, x) in acc.iter_mut().zip(chunks.remainder()) {
        *a += x * 0.0;
    }
    ((acc[0] + acc[1]) + (acc[2] + acc[3])) == 0.0
}

/// `a <= b`, false when either is NaN: the form of every range check that must refuse
/// NaN (`!at_most(v, limit)` reads as "not at most").
#[inline]
pub(crate) fn at_most(a: f64, b: f64) -> bool {
    a <= b
}

/// The largest magnitude in `v`, or `+inf` if an entry is not finite.
#[inline]
pub(crate) fn max_abs(v: &[f64]) -> f64 {
    let mut m = 0.0f64;
    for &a in v {
        let a = a.abs();
        if a > m {
            m = a;
        }
    }
    if all_finite(v) { m } else { f64::INFINITY }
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
