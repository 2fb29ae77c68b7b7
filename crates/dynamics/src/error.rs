//! The error type of the dynamics crate.
//!
//! Every fallible function returns [`DynamicsError`]; each variant names the offending
//! field or argument so that a user can find the mistake without a debugger.

use thiserror::Error;

/// Everything that can go wrong when building a model or evaluating its dynamics.
#[derive(Debug, Clone, PartialEq, Error)]
#[non_exhaustive]
pub enum DynamicsError {
    /// A vector or matrix argument has the wrong size.
    #[error("`{name}` has length {got}, expected {expected}")]
    WrongLength {
        /// Name of the argument (e.g. `q`, `qd`, `tau`).
        name: &'static str,
        /// The length that was given.
        got: usize,
        /// The length the model requires.
        expected: usize,
    },
    /// A matrix argument has the wrong shape.
    #[error("`{name}` is {got_rows}x{got_cols}, expected {rows}x{cols}")]
    WrongShape {
        /// Name of the argument.
        name: &'static str,
        /// Rows given.
        got_rows: usize,
        /// Columns given.
        got_cols: usize,
        /// Rows expected.
        rows: usize,
        /// Columns expected.
        cols: usize,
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
    /// A result of a checked computation is NaN or infinite although every input was
    /// finite: the computation overflowed (e.g. `qd = 1e200` makes the Coriolis terms
    /// `~ qd^2` overflow). Nothing non-finite is returned silently; the output buffer then
    /// holds the partial result and must not be used.
    #[error(
        "`{quantity}{}` is not finite ({value}): the computation overflowed; the inputs \
         are too large for the model (every input was finite)",
        fmt_index(*.index, *.column)
    )]
    NonFiniteResult {
        /// The computed quantity, e.g. `tau`, `qdd`, `M`, `J`.
        quantity: &'static str,
        /// Index of the first non-finite entry (the row of a matrix).
        index: usize,
        /// Column of the entry for a matrix quantity, `None` for a vector or scalar.
        column: Option<usize>,
        /// The offending value.
        value: f64,
    },
    /// A workspace was made for a model with another number of joints.
    #[error("workspace was built for {got} joints but the model has {expected}")]
    WorkspaceMismatch {
        /// Joints the workspace was sized for.
        got: usize,
        /// Joints of the model.
        expected: usize,
    },
    /// A model parameter is invalid (negative mass, bad inertia, bad limits, ...).
    #[error("invalid parameter `{field}`: {reason}")]
    InvalidParameter {
        /// Path of the field, e.g. `joint[2].mass`.
        field: String,
        /// What is wrong with it.
        reason: String,
    },
    /// A robot file (TOML/JSON) could not be parsed.
    #[error("cannot parse robot file {source_name}: {message}")]
    Parse {
        /// File name or `<string>`.
        source_name: String,
        /// The parser's message (it names the line and the field).
        message: String,
    },
    /// A robot file does not exist (a path that names no file, rather than an unknown
    /// shipped name).
    #[error("no such file: {path}")]
    FileNotFound {
        /// The path as given.
        path: String,
    },
    /// A file could not be read.
    #[error("cannot read {path}: {message}")]
    Io {
        /// The path.
        path: String,
        /// The operating system's message.
        message: String,
    },
    /// A URDF describes something invalid or unsupported.
    #[error("URDF: {0}")]
    Urdf(String),
    /// No shipped robot has that name.
    #[error("unknown robot `{name}` (shipped robots: {known})")]
    UnknownRobot {
        /// The requested name.
        name: String,
        /// Comma-separated list of the shipped names.
        known: String,
    },
    /// The joint-space inertia matrix is not positive definite (e.g. massless chain).
    #[error("mass matrix is not positive definite (pivot {pivot} = {value:e})")]
    SingularMassMatrix {
        /// Index of the failing pivot.
        pivot: usize,
        /// The pivot value.
        value: f64,
    },
    /// An operation needs data that this model does not have (e.g. DC-motor constants).
    #[error("model has no {what}")]
    Missing {
        /// What is missing.
        what: &'static str,
    },
    /// The operation is not defined for a model edited to keep gravity only.
    #[error("`{operation}` is not defined for a gravity-only model")]
    GravityOnly {
        /// The refused operation.
        operation: &'static str,
    },
    /// Numerical inverse kinematics did not converge.
    #[error(
        "inverse kinematics did not converge after {iterations} iterations \
         (position error {position_error:e} m, orientation error {orientation_error:e} rad)"
    )]
    IkNotConverged {
        /// Iterations performed.
        iterations: usize,
        /// Final position error norm (m).
        position_error: f64,
        /// Final orientation error norm (rad); 0 for position-only IK.
        orientation_error: f64,
    },
}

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

fn fmt_index(index: usize, column: Option<usize>) -> String {
    match column {
        Some(c) => format!("[{index}, {c}]"),
        None => format!("[{index}]"),
    }
}

/// Shorthand for `Result<T, DynamicsError>`.
pub type Result<T> = std::result::Result<T, DynamicsError>;

/// Checks that `v` has length `expected` and only finite entries.
#[inline]
pub(crate) fn check_vec(name: &'static str, v: &[f64], expected: usize) -> Result<()> {
    check_len(name, v.len(), expected)?;
    check_finite(name, v)
}

/// Checks a length.
#[inline]
pub(crate) fn check_len(name: &'static str, got: usize, expected: usize) -> Result<()> {
    if got != expected {
        return Err(DynamicsError::WrongLength {
            name,
            got,
            expected,
        });
    }
    Ok(())
}

/// Checks that every entry is finite.
#[inline]
pub(crate) fn check_finite(name: &'static str, v: &[f64]) -> Result<()> {
    for (index, &value) in v.iter().enumerate() {
        if !value.is_finite() {
            return Err(DynamicsError::NonFinite { name, index, value });
        }
    }
    Ok(())
}

/// Checks that every entry of a computed vector is finite: a cheap scan that allocates
/// nothing on success.
#[inline]
pub(crate) fn check_result(quantity: &'static str, v: &[f64]) -> Result<()> {
    match v.iter().position(|x| !x.is_finite()) {
        None => Ok(()),
        Some(index) => Err(DynamicsError::NonFiniteResult {
            quantity,
            index,
            column: None,
            value: v[index],
        }),
    }
}

/// Checks that every entry of a computed matrix is finite (allocation-free on success).
#[inline]
pub(crate) fn check_result_matrix(
    quantity: &'static str,
    m: &nalgebra::DMatrix<f64>,
) -> Result<()> {
    match m.as_slice().iter().position(|x| !x.is_finite()) {
        None => Ok(()),
        Some(k) => {
            let rows = m.nrows().max(1);
            Err(DynamicsError::NonFiniteResult {
                quantity,
                index: k % rows,
                column: Some(k / rows),
                value: m.as_slice()[k],
            })
        }
    }
}

/// Checks a computed scalar.
#[inline]
pub(crate) fn check_result_scalar(quantity: &'static str, v: f64) -> Result<f64> {
    if v.is_finite() {
        Ok(v)
    } else {
        Err(DynamicsError::NonFiniteResult {
            quantity,
            index: 0,
            column: None,
            value: v,
        })
    }
}

/// Checks the shape of an output matrix.
#[inline]
pub(crate) fn check_shape(
    name: &'static str,
    got: (usize, usize),
    rows: usize,
    cols: usize,
) -> Result<()> {
    if got != (rows, cols) {
        return Err(DynamicsError::WrongShape {
            name,
            got_rows: got.0,
            got_cols: got.1,
            rows,
            cols,
        });
    }
    Ok(())
}

/// Builds an [`DynamicsError::InvalidParameter`].
pub(crate) fn invalid(field: impl Into<String>, reason: impl Into<String>) -> DynamicsError {
    DynamicsError::InvalidParameter {
        field: field.into(),
        reason: reason.into(),
    }
}
