//! Fixed-step integrators of `qdd = f(q, qd)`.

use serde::{Deserialize, Serialize};

/// The integration scheme of one sub-step.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Integrator {
    /// Classical fourth-order Runge-Kutta: four dynamics evaluations per sub-step. Energy
    /// error of the unforced, frictionless PUMA 560 at 1 ms over 10 s: 6e-13 relative
    /// (test bound 1e-6).
    #[default]
    Rk4,
    /// Semi-implicit (symplectic) Euler: `qd += h qdd(q, qd); q += h qd`. One evaluation
    /// per sub-step; first order. Energy error of the same PUMA 560 run: 1.4e-3 relative
    /// (test bound 5e-3), growing roughly in proportion to `h`.
    SemiImplicitEuler,
}
