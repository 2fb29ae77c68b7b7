//! # invdyn-controller
//!
//! Control laws of thesis chapters 2-3 (PD, feedforward, computed torque, adaptive),
//! learned feedforward and the budgeted multi-rate 1 kHz scheduler.
//!
//! This crate is a placeholder in the workspace layout of `DESIGN.md` section 1; the
//! controllers land with the issue "Controller crate". It deliberately exports nothing yet.
#![forbid(unsafe_code)]
