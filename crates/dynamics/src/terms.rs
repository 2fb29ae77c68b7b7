//! The terms of the joint-space equation of motion (2.23) and the full inverse dynamics
//! with the drive model: `tau = (M(q) + diag(G^2 J_m)) qdd + C(q, qd) qd + G(q) + tau_f(qd)`.

use nalgebra::{DMatrix, Vector3};

use crate::crba::crba_unchecked;
use crate::error::{
    DynamicsError, Result, check_len, check_result, check_result_matrix, check_result_scalar,
    check_shape, check_vec,
};
use crate::model::Model;
use crate::rne::{rne_unchecked, rne_zero_acceleration_unchecked};
use crate::workspace::Workspace;

/// Full inverse dynamics as the Robotics Toolbox's default `rne`: rigid body (2.23) plus
/// armature `G^2 J_m qdd` plus the torque to overcome friction (2.26).
///
/// For a model edited with [`Model::gravity_only`] this is `G(q)` alone (the "gravity
/// prior" of thesis chapter 5). Errors on wrong lengths, non-finite inputs and a
/// non-finite result ([`DynamicsError::NonFiniteResult`] naming `tau`: finite inputs
/// so large that the torque overflows). Never allocates.
pub fn inverse_dynamics(
    model: &Model,
    ws: &mut Workspace,
    q: &[f64],
    qd: &[f64],
    qdd: &[f64],
    tau: &mut [f64],
) -> Result<()> {
    ws.check(model)?;
    let n = model.dof();
    check_vec("q", q, n)?;
    check_vec("qd", qd, n)?;
    check_vec("qdd", qdd, n)?;
    check_len("tau", tau.len(), n)?;
    let g = model.gravity_base;
    if model.is_gravity_only() {
        rne_zero_acceleration_unchecked(model, ws, q, None, &g, tau);
        return check_result("tau", tau);
    }
    rne_unchecked(model, ws, q, qd, qdd, &g, tau);
    for (i, j) in model.joints().iter().enumerate() {
        tau[i] += model.cached[i].armature * qdd[i] + j.drive.friction_torque(qd[i]);
    }
    check_result("tau", tau)
}

/// Gravity load `G(q)` (2.22): the torque that holds the arm still against gravity.
pub fn gravity_torque(
    model: &Model,
    ws: &mut Workspace,
    q: &[f64],
    g_out: &mut [f64],
) -> Result<()> {
    ws.check(model)?;
    let n = model.dof();
    check_vec("q", q, n)?;
    check_len("g", g_out.len(), n)?;
    rne_zero_acceleration_unchecked(model, ws, q, None, &model.gravity_base, g_out);
    check_result("g", g_out)
}

/// Coriolis and centripetal torque `C(q, qd) qd` (2.21).
pub fn coriolis_torque(
    model: &Model,
    ws: &mut Workspace,
    q: &[f64],
    qd: &[f64],
    c_out: &mut [f64],
) -> Result<()> {
    ws.check(model)?;
    let n = model.dof();
    check_vec("q", q, n)?;
    check_vec("qd", qd, n)?;
    check_len("c", c_out.len(), n)?;
    rne_zero_acceleration_unchecked(model, ws, q, Some(qd), &Vector3::zeros(), c_out);
    check_result("c", c_out)
}

/// Joint-side friction compensation torque `tau_f(qd)` (2.26) per joint: viscous
/// `G^2 B_m qd` plus Coulomb `|G| Tc(sign qd)`.
pub fn friction_torque(model: &Model, qd: &[f64], out: &mut [f64]) -> Result<()> {
    let n = model.dof();
    check_vec("qd", qd, n)?;
    check_len("friction", out.len(), n)?;
    for (i, j) in model.joints().iter().enumerate() {
        out[i] = j.drive.friction_torque(qd[i]);
    }
    check_result("friction", out)
}

/// The Coriolis matrix `C(q, qd)` with Christoffel symbols of the first kind, so that
/// `C qd` is the Coriolis/centripetal torque and `dM/dt - 2 C` is skew symmetric. It equals
/// the Robotics Toolbox's `coriolis()`.
///
/// Computed exactly (no finite differences) by polarisation of the quadratic form
/// `Q(v) = RNE(q, v, 0, g = 0)`: column `k` is `(Q(qd + e_k) - Q(qd) - Q(e_k)) / 2`.
/// Costs `2 n + 1` RNE passes. Never allocates.
pub fn coriolis_matrix(
    model: &Model,
    ws: &mut Workspace,
    q: &[f64],
    qd: &[f64],
    c_out: &mut DMatrix<f64>,
) -> Result<()> {
    ws.check(model)?;
    let n = model.dof();
    check_vec("q", q, n)?;
    check_vec("qd", qd, n)?;
    check_shape("C", c_out.shape(), n, n)?;
    let zero_g = Vector3::zeros();
    let zeros = std::mem::take(&mut ws.zeros);
    let mut v = std::mem::take(&mut ws.tmp_a);
    let mut q_qd = std::mem::take(&mut ws.tmp_b);
    let mut q_v = std::mem::take(&mut ws.tmp_c);
    rne_unchecked(
        model,
        ws,
        q,
        qd,
        zeros.as_slice(),
        &zero_g,
        q_qd.as_mut_slice(),
    );
    for k in 0..n {
        v.fill(0.0);
        v[k] = 1.0;
        rne_unchecked(
            model,
            ws,
            q,
            v.as_slice(),
            zeros.as_slice(),
            &zero_g,
            q_v.as_mut_slice(),
        );
        for i in 0..n {
            c_out[(i, k)] = -q_qd[i] - q_v[i];
        }
        v.copy_from_slice(qd);
        v[k] += 1.0;
        rne_unchecked(
            model,
            ws,
            q,
            v.as_slice(),
            zeros.as_slice(),
            &zero_g,
            q_v.as_mut_slice(),
        );
        for i in 0..n {
            c_out[(i, k)] = 0.5 * (c_out[(i, k)] + q_v[i]);
        }
    }
    ws.zeros = zeros;
    ws.tmp_a = v;
    ws.tmp_b = q_qd;
    ws.tmp_c = q_v;
    check_result_matrix("C", c_out)
}

/// Kinetic energy `1/2 qd^T M(q) qd` (2.18) of the rigid bodies (armature excluded).
pub fn kinetic_energy(model: &Model, ws: &mut Workspace, q: &[f64], qd: &[f64]) -> Result<f64> {
    ws.check(model)?;
    let n = model.dof();
    check_vec("q", q, n)?;
    check_vec("qd", qd, n)?;
    let mut m = std::mem::take(&mut ws.mass);
    crba_unchecked(model, ws, q, &mut m);
    let mut e = 0.0;
    for i in 0..n {
        for j in 0..n {
            e += qd[i] * m[(i, j)] * qd[j];
        }
    }
    ws.mass = m;
    check_result_scalar("kinetic_energy", 0.5 * e)
}

/// Potential energy `-sum_i m_i g^T r_ci` (2.19) with the model's gravity (zero at the
/// world origin).
pub fn potential_energy(model: &Model, ws: &mut Workspace, q: &[f64]) -> Result<f64> {
    crate::kinematics::update_world_poses(model, ws, q)?;
    let g = model.gravity();
    let mut v = 0.0;
    for (i, j) in model.joints().iter().enumerate() {
        let c = ws.world_rot[i] * j.inertial.com + ws.world_pos[i];
        v -= j.inertial.mass * g.dot(&c);
    }
    check_result_scalar("potential_energy", v)
}

/// Refuses an operation on a gravity-only model.
pub(crate) fn refuse_gravity_only(model: &Model, operation: &'static str) -> Result<()> {
    if model.is_gravity_only() {
        return Err(DynamicsError::GravityOnly { operation });
    }
    Ok(())
}
