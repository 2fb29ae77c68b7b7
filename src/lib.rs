//! # invdyn
//!
//! Umbrella crate of the invdyn workspace: re-exports the crates so that one dependency
//! gives the whole toolkit, and runs the thesis' experiments (chapters 4-6).
//!
//! * [`dynamics`]: robot models, kinematics, RNE, CRBA, forward dynamics, regressor.
//! * [`sim`]: fixed-step plant, sensors, trajectories, MCAP logs.
//! * [`lwpr`]: Locally Weighted Projection Regression with priors.
//! * [`controller`]: control laws, learned control, budgeted scheduling.
//! * [`fit`]: train and evaluate a learner on CSV files (`invdyn fit`).
//! * [`experiments`]: the thesis' tables as headless runs (`invdyn run`).
//! * [`atomic`]: output files written under a temporary name and renamed when complete.
pub mod atomic;
pub mod experiments;
pub mod fit;

/// The version of invdyn (the workspace's version).
pub const VERSION: &str = env!("CARGO_PKG_VERSION");

/// The git commit this build was made from, where the build had one (set by `build.rs`).
pub const GIT_COMMIT: Option<&str> = option_env!("INVDYN_GIT_COMMIT");

/// `VERSION`, followed by ` (git <commit>)` where the build had a commit.
pub const VERSION_LINE: &str = env!("INVDYN_VERSION_LINE");

/// What built these results: `{"version": ..., "git_commit": ... or null}`, as every
/// `summary.json` records it under `invdyn`.
pub fn provenance() -> serde_json::Value {
    serde_json::json!({ "version": VERSION, "git_commit": GIT_COMMIT })
}

pub use invdyn_controller as controller;
pub use invdyn_dynamics as dynamics;
pub use invdyn_lwpr as lwpr;
pub use invdyn_sim as sim;
pub use invdyn_sogp as sogp;
