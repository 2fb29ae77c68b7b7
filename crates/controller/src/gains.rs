//! Feedback gains of (2.30) / (2.38).

use serde::{Deserialize, Serialize};

use crate::error::{Result, invalid};

/// Per-joint proportional and derivative gains.
///
/// For PD and feedforward control (2.30, 2.37-2.38) they are torque gains (N m/rad,
/// N m s/rad); for computed-torque forms (2.41-2.42) they are acceleration gains (1/s^2,
/// 1/s) shaping the error dynamics (2.43) `e'' + K_d e' + K_p e = 0`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Gains {
    /// Proportional gains `K_p`.
    pub kp: Vec<f64>,
    /// Derivative gains `K_d`.
    pub kd: Vec<f64>,
}

impl Gains {
    /// Acceleration gains giving every joint the error dynamics of natural frequency
    /// `omega` (rad/s) and damping ratio `zeta`: `K_p = omega^2`, `K_d = 2 zeta omega`.
    pub fn from_natural_frequency(n: usize, omega: f64, zeta: f64) -> Self {
        Self {
            kp: vec![omega * omega; n],
            kd: vec![2.0 * zeta * omega; n],
        }
    }

    /// Checks lengths and values (finite, non-negative).
    pub fn validate(&self, n: usize) -> Result<()> {
        for (name, g) in [("kp", &self.kp), ("kd", &self.kd)] {
            if g.len() != n {
                return Err(invalid(
                    format!("gains.{name}"),
                    format!("has {} values for {n} joints", g.len()),
                ));
            }
            if let Some(i) = g.iter().position(|v| !(v.is_finite() && *v >= 0.0)) {
                return Err(invalid(
                    format!("gains.{name}[{i}]"),
                    "must be finite and >= 0",
                ));
            }
        }
        Ok(())
    }
}
