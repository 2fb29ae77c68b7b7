//! # invdyn
//!
//! Umbrella crate of the invdyn workspace: re-exports the crates so that one dependency
//! gives the whole toolkit. Experiments (thesis chapters 4-6) join with later issues.
//!
//! * [`dynamics`]: robot models, kinematics, RNE, CRBA, forward dynamics, regressor.
//! * [`sim`]: fixed-step plant, sensors, trajectories, MCAP logs.
//! * [`lwpr`]: Locally Weighted Projection Regression with priors.
//! * [`controller`]: control laws, learned control, budgeted scheduling.
//! * [`fit`]: train and evaluate a learner on CSV files (`invdyn fit`).
//! * [`experiments`]: the thesis' tables as headless runs (`invdyn run`).
pub mod experiments;
pub mod fit;

pub use invdyn_controller as controller;
pub use invdyn_dynamics as dynamics;
pub use invdyn_lwpr as lwpr;
pub use invdyn_sim as sim;
pub use invdyn_sogp as sogp;
