//! Joint drives: gearbox, motor armature, friction (2.26) and the DC-motor voltage model
//! (2.27-2.29).
//!
//! Conventions follow the Robotics Toolbox (see `docs/algorithms.md`, "Joint drives"): the motor-side
//! parameters `J_m`, `B_m`, `Tc` are reflected to the joint through the gear ratio `G`
//! (only `|G|` and `G^2` matter; the sign encodes the motor direction):
//!
//! * armature inertia on the joint side: `G^2 J_m` (added to the diagonal of M(q));
//! * viscous friction on the joint side: `G^2 B_m qd`;
//! * Coulomb friction on the joint side: `|G| Tc+` for `qd > 0`, `|G| Tc-` for `qd < 0`
//!   (`Tc-` is negative), zero at `qd == 0`.

use serde::{Deserialize, Serialize};

use crate::error::{Num, Result, invalid};
use crate::limits::{
    MAX_GEAR_RATIO, MAX_JOINT_TORQUE, MAX_JOINT_VISCOUS, MAX_LINK_INERTIA, MAX_MOTOR_CONSTANT,
    MAX_MOTOR_RESISTANCE, MAX_MOTOR_VOLTAGE, MIN_MOTOR_RESISTANCE,
};

/// Gearbox, motor armature and friction of one joint, all given on the **motor side**.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Drive {
    /// Gear ratio motor:joint `G` (signed; friction and inertia use `|G|`, `G^2`).
    pub gear_ratio: f64,
    /// Motor (armature) inertia `J_m`, kg m^2.
    pub motor_inertia: f64,
    /// Viscous friction `B_m`, N m s/rad.
    pub viscous: f64,
    /// Coulomb friction `[Tc+, Tc-]`, N m: `Tc+ >= 0` acts for `qd > 0`, `Tc- <= 0` for
    /// `qd < 0`.
    pub coulomb: [f64; 2],
}

impl Default for Drive {
    fn default() -> Self {
        Self {
            gear_ratio: 1.0,
            motor_inertia: 0.0,
            viscous: 0.0,
            coulomb: [0.0, 0.0],
        }
    }
}

impl Drive {
    /// Joint-side reflected armature inertia `G^2 J_m`.
    #[inline]
    pub fn armature(&self) -> f64 {
        self.gear_ratio * self.gear_ratio * self.motor_inertia
    }

    /// Joint-side viscous coefficient `G^2 B_m`.
    #[inline]
    pub fn joint_viscous(&self) -> f64 {
        self.gear_ratio * self.gear_ratio * self.viscous
    }

    /// Joint-side Coulomb levels `[|G| Tc+, |G| Tc-]`.
    #[inline]
    pub fn joint_coulomb(&self) -> [f64; 2] {
        let g = self.gear_ratio.abs();
        [g * self.coulomb[0], g * self.coulomb[1]]
    }

    /// Torque needed to overcome friction at joint velocity `qd` (2.26):
    /// `G^2 B_m qd + |G| Tc(sign qd)`. This is the *negative* of the torque the friction
    /// applies (the Robotics Toolbox's `-Link.friction(qd)`).
    #[inline]
    pub fn friction_torque(&self, qd: f64) -> f64 {
        let [cp, cn] = self.joint_coulomb();
        let coulomb = if qd > 0.0 {
            cp
        } else if qd < 0.0 {
            cn
        } else {
            0.0
        };
        self.joint_viscous() * qd + coulomb
    }

    /// Checks the parameters (the rules of [`crate::limits`]); `field` names the joint in
    /// error messages, each of which gives the value and what is allowed:
    ///
    /// * `gear_ratio` finite with `1 / MAX_GEAR_RATIO <= |G| <= MAX_GEAR_RATIO`;
    /// * `motor_inertia`, `viscous`, `coulomb[0]` finite and `>= 0`, `coulomb[1]` finite
    ///   and `<= 0`;
    /// * on the joint side, `G^2 J_m <= MAX_LINK_INERTIA`, `G^2 B_m <= MAX_JOINT_VISCOUS`
    ///   and `|G| |Tc| <= MAX_JOINT_TORQUE`.
    pub fn validate(&self, field: &str) -> Result<()> {
        let g = self.gear_ratio;
        if !(g.is_finite() && (1.0 / MAX_GEAR_RATIO..=MAX_GEAR_RATIO).contains(&g.abs())) {
            let why = if g == 0.0 { "must not be zero; " } else { "" };
            return Err(invalid(
                format!("{field}.gear_ratio"),
                format!(
                    "{why}must be finite with {:e} <= |G| <= {MAX_GEAR_RATIO:e} \
                     (MAX_GEAR_RATIO), got {}",
                    1.0 / MAX_GEAR_RATIO,
                    Num(g)
                ),
            ));
        }
        let nonneg = |name: &str, v: f64| -> Result<()> {
            if !(v.is_finite() && v >= 0.0) {
                return Err(invalid(
                    format!("{field}.{name}"),
                    format!("must be finite and >= 0, got {}", Num(v)),
                ));
            }
            Ok(())
        };
        nonneg("motor_inertia", self.motor_inertia)?;
        nonneg("viscous", self.viscous)?;
        nonneg("coulomb[0]", self.coulomb[0])?;
        if !self.coulomb[1].is_finite() || self.coulomb[1] > 0.0 {
            return Err(invalid(
                format!("{field}.coulomb[1]"),
                format!(
                    "(Tc-) must be finite and <= 0, got {}",
                    Num(self.coulomb[1])
                ),
            ));
        }
        // Joint-side bounds, with a relative slack of 1e-12 so that values recovered from
        // joint-side parameters (`theta / G^2`, see `Model::try_set_parameters`) at the
        // bound itself are not refused for a rounding error.
        let slack = 1.0 + 1e-12;
        let [cp, cn] = self.joint_coulomb();
        for (name, what, v, max, max_name) in [
            (
                "motor_inertia",
                "armature G^2 J_m",
                self.armature(),
                MAX_LINK_INERTIA,
                "MAX_LINK_INERTIA",
            ),
            (
                "viscous",
                "viscous G^2 B_m",
                self.joint_viscous(),
                MAX_JOINT_VISCOUS,
                "MAX_JOINT_VISCOUS",
            ),
            (
                "coulomb[0]",
                "Coulomb |G| Tc+",
                cp,
                MAX_JOINT_TORQUE,
                "MAX_JOINT_TORQUE",
            ),
            (
                "coulomb[1]",
                "Coulomb |G| |Tc-|",
                -cn,
                MAX_JOINT_TORQUE,
                "MAX_JOINT_TORQUE",
            ),
        ] {
            if v.is_nan() || v > max * slack {
                return Err(invalid(
                    format!("{field}.{name}"),
                    format!(
                        "gives a joint-side {what} of {v:e} with G = {g}; at most {max:e} \
                         ({max_name}) is allowed"
                    ),
                ));
            }
        }
        Ok(())
    }
}

/// Constants of a permanent-magnet DC motor driving one joint (thesis 2.27).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DcMotor {
    /// Torque constant `k_m`, N m / A.
    pub k_m: f64,
    /// Back-EMF constant `k_b`, V s / rad.
    pub k_b: f64,
    /// Armature resistance `r_a`, ohm.
    pub r_a: f64,
    /// Voltage limit `v_max`, V (commands saturate at `+-v_max`).
    pub v_max: f64,
    /// Encoder lines per motor revolution (quadrature gives 4 counts per line).
    pub encoder_lines: u32,
}

impl DcMotor {
    /// Checks the constants; `field` names the joint in error messages: `k_m` and `k_b`
    /// in `(0, MAX_MOTOR_CONSTANT]`, `r_a` in `[MIN_MOTOR_RESISTANCE,
    /// MAX_MOTOR_RESISTANCE]`, `v_max` in `(0, MAX_MOTOR_VOLTAGE]` (see [`crate::limits`]),
    /// `encoder_lines >= 1`.
    pub fn validate(&self, field: &str) -> Result<()> {
        for (name, v, min, max, what) in [
            (
                "k_m",
                self.k_m,
                0.0,
                MAX_MOTOR_CONSTANT,
                "MAX_MOTOR_CONSTANT",
            ),
            (
                "k_b",
                self.k_b,
                0.0,
                MAX_MOTOR_CONSTANT,
                "MAX_MOTOR_CONSTANT",
            ),
            (
                "r_a",
                self.r_a,
                MIN_MOTOR_RESISTANCE,
                MAX_MOTOR_RESISTANCE,
                "MIN/MAX_MOTOR_RESISTANCE",
            ),
            (
                "v_max",
                self.v_max,
                0.0,
                MAX_MOTOR_VOLTAGE,
                "MAX_MOTOR_VOLTAGE",
            ),
        ] {
            let ok = v.is_finite() && v <= max && if min > 0.0 { v >= min } else { v > 0.0 };
            if !ok {
                let low = if min > 0.0 {
                    format!(">= {min:e}")
                } else {
                    "> 0".to_string()
                };
                return Err(invalid(
                    format!("{field}.{name}"),
                    format!(
                        "must be finite, {low} and <= {max:e} ({what}), got {}",
                        Num(v)
                    ),
                ));
            }
        }
        if self.encoder_lines == 0 {
            return Err(invalid(
                format!("{field}.encoder_lines"),
                "must be >= 1, got 0",
            ));
        }
        Ok(())
    }

    /// Joint-side torque per volt `g_r k_m / r_a` (right-hand side of 2.29).
    #[inline]
    pub fn torque_per_volt(&self, drive: &Drive) -> f64 {
        drive.gear_ratio * self.k_m / self.r_a
    }

    /// Joint-side damping `g_r^2 (B_m + k_b k_m / r_a)` of (2.29), with the back-EMF term
    /// as derived from (2.27)-(2.28) (the thesis prints `k_b k_m / g_r`, a typo).
    #[inline]
    pub fn joint_damping(&self, drive: &Drive) -> f64 {
        drive.gear_ratio * drive.gear_ratio * (drive.viscous + self.k_b * self.k_m / self.r_a)
    }

    /// Voltage that produces joint motion `(qd, qdd)` against the load torque `tau_load`
    /// (rigid-body torque plus Coulomb friction), the inverse of (2.29):
    /// `v = (r_a / (g_r k_m)) (tau_load + g_r^2 J_m qdd + g_r^2 (B_m + k_b k_m / r_a) qd)`.
    #[inline]
    pub fn voltage(&self, drive: &Drive, tau_load: f64, qd: f64, qdd: f64) -> f64 {
        (tau_load + drive.armature() * qdd + self.joint_damping(drive) * qd)
            / self.torque_per_volt(drive)
    }

    /// Joint-side torque the motor delivers at voltage `v` and joint velocity `qd`, after
    /// its own viscous friction and back-EMF: `g_r (k_m / r_a) v - g_r^2 (B_m + k_b k_m /
    /// r_a) qd` (2.29). The arm then obeys `(M + diag(g_r^2 J_m)) qdd + C qd + G + tau_c =
    /// joint_torque`.
    #[inline]
    pub fn joint_torque(&self, drive: &Drive, v: f64, qd: f64) -> f64 {
        self.torque_per_volt(drive) * v - self.joint_damping(drive) * qd
    }
}
