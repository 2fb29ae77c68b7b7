//! # invdyn
//!
//! Umbrella crate: re-exports the workspace crates. Experiments join with later issues.
pub use invdyn_dynamics as dynamics;
