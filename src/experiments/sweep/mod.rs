//! Monte Carlo sweeps: many runs of one experiment over sampled parameters, one row of
//! results per (sample, controller).
//!
//! * [`table`]: the columnar results table, its Parquet and CSV files (written
//!   atomically, read back to resume) and the crash-safe journal of finished rows.
//! * [`stats`]: summary statistics of the results, grouped by controller and binned
//!   along a swept parameter.

pub mod stats;
pub mod table;
