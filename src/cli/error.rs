//! [`CliError`]: every way an `invdyn` command can fail, each naming what was wrong
//! (the file, the row and line, the column) so that the user can fix the input.

use invdyn_dynamics::DynamicsError;
use thiserror::Error;

/// A failed command. `main` prints it as `error: {self}` and exits with status 1.
#[derive(Debug, Error)]
pub enum CliError {
    /// An experiment failed.
    #[error(transparent)]
    Experiment(#[from] invdyn::experiments::ExperimentError),
    /// `invdyn fit` failed (bad data, configuration or learner).
    #[error(transparent)]
    Fit(#[from] invdyn::fit::FitError),
    /// No shipped robot of that name and no such file.
    #[error("{0}")]
    UnknownRobot(DynamicsError),
    /// The robot exists but could not be loaded (parse error, invalid parameter, ...).
    #[error("cannot load robot `{robot}`: {source}")]
    Robot {
        /// The `--robot` argument.
        robot: String,
        /// What the loader reported.
        source: DynamicsError,
    },
    /// `--tip` was given for a robot that is not a URDF file.
    #[error(
        "--tip applies only to URDF robots (a .urdf file); `{robot}` is not one \
         (leave --tip out: its tool frame is defined by the robot file)"
    )]
    TipNotUrdf {
        /// The `--robot` argument.
        robot: String,
    },
    /// Arguments that contradict each other (e.g. `--quantity tau-full --model rigid`).
    #[error("{0}")]
    Usage(String),
    /// A file could not be read.
    #[error("cannot read {path}: {source}")]
    Read {
        /// The path (`<stdin>` for stdin).
        path: String,
        /// The operating system's error.
        source: std::io::Error,
    },
    /// The output could not be written.
    #[error("cannot write {path}: {source}")]
    Write {
        /// The path (`<stdout>` for stdout).
        path: String,
        /// The operating system's error.
        source: std::io::Error,
    },
    /// The input is not well-formed CSV.
    #[error("{path}: {message}")]
    Csv {
        /// The input path.
        path: String,
        /// What the CSV reader reported (with the line).
        message: String,
    },
    /// The header does not match what the quantity needs for this robot.
    #[error("{path}: bad header: {message}")]
    Header {
        /// The input path.
        path: String,
        /// Which column is wrong or missing, and the header expected.
        message: String,
    },
    /// A data row has the wrong number of fields.
    #[error("{path}: row {row} (line {line}) has {got} fields, the header has {expected}")]
    FieldCount {
        /// The input path.
        path: String,
        /// 1-based data row (the header is not counted).
        row: usize,
        /// 1-based line in the file.
        line: u64,
        /// Fields in the row.
        got: usize,
        /// Fields in the header.
        expected: usize,
    },
    /// A value is not a number, or not finite.
    #[error("{path}: row {row} (line {line}), column {column} `{name}`: {reason}")]
    Value {
        /// The input path.
        path: String,
        /// 1-based data row (the header is not counted).
        row: usize,
        /// 1-based line in the file.
        line: u64,
        /// 1-based column.
        column: usize,
        /// The column's header name.
        name: String,
        /// What is wrong with the value.
        reason: String,
    },
    /// A computed value is NaN or infinite (an extreme state or robot parameter): refused
    /// rather than written.
    #[error(
        "{path}: row {row} (line {line}): `{quantity}` gives {value} in column `{column}`, \
         not a finite number (the state or the robot's parameters are too extreme for \
         double precision); nothing was written"
    )]
    NonFinite {
        /// The input path.
        path: String,
        /// 1-based data row.
        row: usize,
        /// 1-based line in the file.
        line: u64,
        /// The quantity computed.
        quantity: &'static str,
        /// The output column's name.
        column: String,
        /// The value.
        value: f64,
    },
    /// The dynamics computation refused a row (e.g. a singular mass matrix).
    #[error("{path}: row {row} (line {line}): {source}")]
    Compute {
        /// The input path.
        path: String,
        /// 1-based data row.
        row: usize,
        /// 1-based line in the file.
        line: u64,
        /// What the dynamics crate reported.
        source: DynamicsError,
    },
}
