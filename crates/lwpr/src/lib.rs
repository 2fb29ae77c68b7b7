//! # invdyn-lwpr
//!
//! Locally Weighted Projection Regression (Vijayakumar, D'Souza and Schaal 2005) with the
//! prior-knowledge initialisation of thesis section 5.2 (Algorithm 4).
//!
//! This crate is a placeholder in the workspace layout of `DESIGN.md` section 1; the
//! algorithm lands with the issue "LWPR crate". It deliberately exports nothing yet.
#![forbid(unsafe_code)]
