//! The arm driven through its DC motors (thesis 2.27-2.29, chapter 6): motor voltages for
//! a desired motion, and the motion produced by given voltages.
//!
//! Per joint, with the corrected back-EMF term (see `docs/algorithms.md`, "DC-motor voltage model"):
//! `g_r^2 J_m qdd + g_r^2 (B_m + k_b k_m / r_a) qd = g_r (k_m / r_a) v - tau_m` (2.29),
//! where the load `tau_m = tau_RBD(q, qd, qdd) + tau_coulomb(qd)` is the rigid-body torque
//! plus the joint-side Coulomb friction.

use crate::error::{DynamicsError, Result, check_len, check_result, check_vec};
use crate::forward::{bias_unchecked, solve_mass_unchecked};
use crate::model::Model;
use crate::rne::rne_unchecked;
use crate::terms::refuse_gravity_only;
use crate::workspace::Workspace;

fn coulomb(drive: &crate::drive::Drive, qd: f64) -> f64 {
    drive.friction_torque(qd) - drive.joint_viscous() * qd
}

/// Motor voltages that produce `(q, qd, qdd)`, the inverse of (2.29) for every joint (no
/// saturation is applied; compare with each motor's `v_max`). Errors if a joint has no
/// DC-motor constants, on non-finite inputs, and on a non-finite result
/// ([`DynamicsError::NonFiniteResult`] naming `v`). Never allocates.
pub fn motor_voltages(
    model: &Model,
    ws: &mut Workspace,
    q: &[f64],
    qd: &[f64],
    qdd: &[f64],
    v: &mut [f64],
) -> Result<()> {
    refuse_gravity_only(model, "motor voltages")?;
    ws.check(model)?;
    let n = model.dof();
    check_vec("q", q, n)?;
    check_vec("qd", qd, n)?;
    check_vec("qdd", qdd, n)?;
    check_len("v", v.len(), n)?;
    if !model.has_motors() {
        return Err(DynamicsError::Missing {
            what: "DC-motor constants on every joint",
        });
    }
    let g = model.gravity_base;
    rne_unchecked(model, ws, q, qd, qdd, &g, v);
    for (i, j) in model.joints().iter().enumerate() {
        if let Some(m) = &j.motor {
            v[i] = m.voltage(&j.drive, v[i] + coulomb(&j.drive, qd[i]), qd[i], qdd[i]);
        }
    }
    check_result("v", v)
}

/// Joint accelerations produced by motor voltages `v` (2.29 coupled through the arm):
///
/// ```text
/// (M(q) + diag(g_r^2 J_m)) qdd = g_r (k_m/r_a) v - g_r^2 (B_m + k_b k_m/r_a) qd
///                                - C(q, qd) qd - G(q) - tau_coulomb(qd)
/// ```
///
/// Voltages are used as given (saturate them before calling). A non-finite result is
/// [`DynamicsError::NonFiniteResult`] naming `qdd`. Never allocates.
pub fn forward_dynamics_voltage(
    model: &Model,
    ws: &mut Workspace,
    q: &[f64],
    qd: &[f64],
    v: &[f64],
    qdd: &mut [f64],
) -> Result<()> {
    refuse_gravity_only(model, "forward dynamics")?;
    ws.check(model)?;
    let n = model.dof();
    check_vec("q", q, n)?;
    check_vec("qd", qd, n)?;
    check_vec("v", v, n)?;
    check_len("qdd", qdd.len(), n)?;
    if !model.has_motors() {
        return Err(DynamicsError::Missing {
            what: "DC-motor constants on every joint",
        });
    }
    bias_unchecked(model, ws, q, qd, qdd);
    for (i, j) in model.joints().iter().enumerate() {
        if let Some(m) = &j.motor {
            qdd[i] = m.joint_torque(&j.drive, v[i], qd[i]) - qdd[i] - coulomb(&j.drive, qd[i]);
        }
    }
    solve_mass_unchecked(model, ws, q, qdd, true)?;
    check_result("qdd", qdd)
}
