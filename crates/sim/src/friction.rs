//! The plant's friction model: viscous plus a smooth Coulomb approximation that neither
//! chatters nor blows up at zero velocity.
//!
//! The ideal Coulomb law (2.26) `tau_c sign(qd)` is discontinuous at `qd = 0`; integrated
//! with a fixed step it makes the velocity chatter around zero. The plant uses instead
//!
//! `tau_c(qd) = |G| Tc+ tanh(qd / eps)` for `qd >= 0` and `|G| |Tc-| tanh(qd / eps)` for
//! `qd < 0`,
//!
//! a stiff smooth approximation with velocity scale `eps` (default 0.01 rad/s). It equals
//! the ideal law to within 0.1 % once `|qd| > 3.8 eps`. Under a constant load
//! `|tau| < |G| Tc` the joint does not stick exactly but creeps at the bounded speed
//! `eps atanh(tau / (|G| Tc))` (3 mrad/s at 30 % of the Coulomb level with the default).
//! Its slope at zero, `|G| Tc / eps`, acts as a viscous damper: with RK4 the step must
//! keep `h |G| Tc / (eps m_ii) < 2.78` (`m_ii` the joint's effective inertia) for
//! stability; the shipped robots are far inside this bound at 1 ms.

use invdyn_dynamics::Drive;
use serde::{Deserialize, Serialize};

/// How the plant models Coulomb friction.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum CoulombModel {
    /// `tanh(qd / velocity_scale)` smoothing (see the module documentation).
    Smooth {
        /// Velocity scale `eps`, rad/s (or m/s).
        velocity_scale: f64,
    },
    /// No Coulomb friction in the plant.
    Off,
}

impl Default for CoulombModel {
    fn default() -> Self {
        CoulombModel::Smooth {
            velocity_scale: 0.01,
        }
    }
}

impl CoulombModel {
    /// Joint-side Coulomb torque opposing the motion (returned with the sign of `qd`, as a
    /// torque the actuator must overcome).
    #[inline]
    pub fn coulomb(&self, drive: &Drive, qd: f64) -> f64 {
        match *self {
            CoulombModel::Off => 0.0,
            CoulombModel::Smooth { velocity_scale } => {
                let [cp, cn] = drive.joint_coulomb();
                let s = (qd / velocity_scale).tanh();
                if s >= 0.0 { cp * s } else { -cn * s }
            }
        }
    }
}
