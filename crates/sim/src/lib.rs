//! # invdyn-sim
//!
//! Fixed-step simulation of a manipulator plant, sensors, trajectories and MCAP logs.
//!
//! This crate is a placeholder in the workspace layout of `DESIGN.md` section 1; the
//! simulator lands with the issue "Simulator". It deliberately exports nothing yet.
#![forbid(unsafe_code)]
