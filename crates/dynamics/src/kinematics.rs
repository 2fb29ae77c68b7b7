//! Forward kinematics (2.4)-(2.5) and the geometric Jacobian (2.7).
//!
//! Every function checks `q` (length, finiteness) and refuses a non-finite result
//! ([`DynamicsError::NonFiniteResult`], e.g. a prismatic `q = 1e308` that overflows the
//! tool position) with an allocation-free scan.

use nalgebra::{DMatrix, Isometry3, Matrix3, Rotation3, Translation3, UnitQuaternion, Vector3};

use crate::error::{
    DynamicsError, Result, check_result, check_result_matrix, check_shape, check_vec, invalid,
};
use crate::model::{JointKind, Model};
use crate::workspace::Workspace;

/// Computes the world pose of every body frame into the workspace (2.4).
pub(crate) fn update_world_poses(model: &Model, ws: &mut Workspace, q: &[f64]) -> Result<()> {
    ws.check(model)?;
    check_vec("q", q, model.dof())?;
    world_poses_unchecked(model, ws, q);
    Ok(())
}

#[inline]
pub(crate) fn world_poses_unchecked(model: &Model, ws: &mut Workspace, q: &[f64]) {
    let base = model.base();
    let mut r_prev: Matrix3<f64> = *base.rotation.to_rotation_matrix().matrix();
    let mut p_prev = base.translation.vector;
    for i in 0..model.dof() {
        let (r, p) = model.cached[i].transform(q[i]);
        p_prev += r_prev * p;
        r_prev *= r;
        ws.world_rot[i] = r_prev;
        ws.world_pos[i] = p_prev;
    }
}

fn to_isometry(r: &Matrix3<f64>, p: &Vector3<f64>) -> Isometry3<f64> {
    let rot = UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(*r));
    Isometry3::from_parts(Translation3::from(*p), rot)
}

/// Pose of the tool (end-effector) frame in the world, `T_n = F(q)` (2.5).
pub fn forward_kinematics(model: &Model, ws: &mut Workspace, q: &[f64]) -> Result<Isometry3<f64>> {
    update_world_poses(model, ws, q)?;
    let n = model.dof() - 1;
    check_pose(
        "tool pose",
        &(to_isometry(&ws.world_rot[n], &ws.world_pos[n]) * model.tool()),
    )
}

/// Refuses a non-finite pose (entries: translation x, y, z, then quaternion i, j, k, w).
#[inline]
fn check_pose(quantity: &'static str, iso: &Isometry3<f64>) -> Result<Isometry3<f64>> {
    check_result(quantity, iso.translation.vector.as_slice())?;
    if let Some(k) = iso.rotation.coords.iter().position(|v| !v.is_finite()) {
        return Err(DynamicsError::NonFiniteResult {
            quantity,
            index: 3 + k,
            column: None,
            value: iso.rotation.coords[k],
        });
    }
    Ok(*iso)
}

/// Refuses a non-finite rotation matrix or position.
#[inline]
fn check_matrix_pose(r: &Matrix3<f64>, p: &Vector3<f64>) -> Result<()> {
    check_result("tool position", p.as_slice())?;
    if let Some(k) = r.as_slice().iter().position(|v| !v.is_finite()) {
        return Err(DynamicsError::NonFiniteResult {
            quantity: "tool rotation",
            index: k % 3,
            column: Some(k / 3),
            value: r.as_slice()[k],
        });
    }
    Ok(())
}

/// Tool pose as a rotation matrix and a position (no quaternion round trip), for callers
/// that need the exact matrix (e.g. comparing with another toolbox's 4x4 transform).
pub fn forward_kinematics_matrix(
    model: &Model,
    ws: &mut Workspace,
    q: &[f64],
) -> Result<(Matrix3<f64>, Vector3<f64>)> {
    update_world_poses(model, ws, q)?;
    let (r, p) = tool_from_workspace(model, ws);
    check_matrix_pose(&r, &p)?;
    Ok((r, p))
}

#[inline]
fn tool_from_workspace(model: &Model, ws: &Workspace) -> (Matrix3<f64>, Vector3<f64>) {
    let n = model.dof() - 1;
    let tool = model.tool();
    let tr = *tool.rotation.to_rotation_matrix().matrix();
    let r = ws.world_rot[n] * tr;
    let p = ws.world_rot[n] * tool.translation.vector + ws.world_pos[n];
    (r, p)
}

/// World pose of link `link` (0-based) in the user's frame convention: the DH frame
/// `{link + 1}` for DH models, the URDF link frame for URDF models.
pub fn link_pose(
    model: &Model,
    ws: &mut Workspace,
    q: &[f64],
    link: usize,
) -> Result<Isometry3<f64>> {
    if link >= model.dof() {
        return Err(invalid(
            "link",
            format!(
                "index {link} out of range (model has {} links)",
                model.dof()
            ),
        ));
    }
    update_world_poses(model, ws, q)?;
    check_pose(
        "link pose",
        &(to_isometry(&ws.world_rot[link], &ws.world_pos[link]) * model.joints()[link].link_frame),
    )
}

/// Geometric Jacobian (2.7) of the tool frame in the world frame, 6 x n with rows
/// `[v_x, v_y, v_z, w_x, w_y, w_z]` (linear velocity of the tool origin, then angular
/// velocity), as the Robotics Toolbox's `jacob0`. Never allocates.
pub fn jacobian(
    model: &Model,
    ws: &mut Workspace,
    q: &[f64],
    jac: &mut DMatrix<f64>,
) -> Result<()> {
    check_shape("J", jac.shape(), 6, model.dof())?;
    update_world_poses(model, ws, q)?;
    let (_, p_tool) = tool_from_workspace(model, ws);
    jacobian_from_workspace(model, ws, &p_tool, jac);
    check_result_matrix("J", jac)
}

/// Tool pose and Jacobian from one kinematic pass (what IK needs per iteration).
pub fn forward_kinematics_and_jacobian(
    model: &Model,
    ws: &mut Workspace,
    q: &[f64],
    jac: &mut DMatrix<f64>,
) -> Result<(Matrix3<f64>, Vector3<f64>)> {
    check_shape("J", jac.shape(), 6, model.dof())?;
    update_world_poses(model, ws, q)?;
    let (r, p) = tool_from_workspace(model, ws);
    jacobian_from_workspace(model, ws, &p, jac);
    check_matrix_pose(&r, &p)?;
    check_result_matrix("J", jac)?;
    Ok((r, p))
}

#[inline]
fn jacobian_from_workspace(
    model: &Model,
    ws: &Workspace,
    p_tool: &Vector3<f64>,
    jac: &mut DMatrix<f64>,
) {
    for i in 0..model.dof() {
        let z: Vector3<f64> = ws.world_rot[i].column(2).into_owned();
        let (v, w) = match model.cached[i].kind {
            JointKind::Revolute => (z.cross(&(p_tool - ws.world_pos[i])), z),
            JointKind::Prismatic => (z, Vector3::zeros()),
        };
        for k in 0..3 {
            jac[(k, i)] = v[k];
            jac[(k + 3, i)] = w[k];
        }
    }
}
