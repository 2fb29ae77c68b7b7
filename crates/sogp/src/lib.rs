//! # invdyn-sogp
//!
//! Sparse online Gaussian processes (Csató and Opper; thesis 3.2.5), SPGP / FITC
//! (Snelson and Ghahramani; thesis 3.2.4), exact GPR and the SE-ARD kernel.
//!
//! This crate is a placeholder in the workspace layout of `DESIGN.md` section 1; the
//! algorithms land with the issue "GP crate". It deliberately exports nothing yet.
#![forbid(unsafe_code)]
