//! Joint-space inertia matrix M(q) (2.17-2.18) by the Composite Rigid Body Algorithm.
//!
//! Composite inertias `(m, h, I_o)` (mass, first moment, inertia about the body origin) are
//! accumulated tip to base; column `i` of M is the wrench that a unit acceleration of joint
//! `i` needs on composite body `i`, projected on the axes of joints `i, i-1, ..., 0`.
//! Cost O(n^2); cross-checked against RNE columns in the tests.

use nalgebra::{DMatrix, Matrix3, Vector3};

use crate::error::{Result, check_result_matrix, check_shape, check_vec};
use crate::model::{JointKind, Model};
use crate::workspace::Workspace;

/// Rigid-body joint-space inertia matrix `M(q)` (no armature). Writes the full symmetric
/// matrix into `m` (n x n). Errors on a wrong shape, a non-finite `q` and a non-finite
/// result ([`crate::DynamicsError::NonFiniteResult`] naming `M`). Never allocates.
pub fn mass_matrix(
    model: &Model,
    ws: &mut Workspace,
    q: &[f64],
    m: &mut DMatrix<f64>,
) -> Result<()> {
    check_inputs(model, ws, q, m)?;
    crba_unchecked(model, ws, q, m);
    check_result_matrix("M", m)
}

/// `M(q) + diag(G^2 J_m)`: the inertia matrix with the reflected motor inertias, as the
/// Robotics Toolbox's `inertia()` of a model with `Jm` set.
pub fn mass_matrix_full(
    model: &Model,
    ws: &mut Workspace,
    q: &[f64],
    m: &mut DMatrix<f64>,
) -> Result<()> {
    check_inputs(model, ws, q, m)?;
    crba_unchecked(model, ws, q, m);
    add_armature(model, m);
    check_result_matrix("M", m)
}

fn check_inputs(model: &Model, ws: &Workspace, q: &[f64], m: &DMatrix<f64>) -> Result<()> {
    ws.check(model)?;
    let n = model.dof();
    check_vec("q", q, n)?;
    check_shape("M", m.shape(), n, n)
}

#[inline]
pub(crate) fn add_armature(model: &Model, m: &mut DMatrix<f64>) {
    for (i, c) in model.cached.iter().enumerate() {
        m[(i, i)] += c.armature;
    }
}

/// CRBA proper; inputs already checked.
pub(crate) fn crba_unchecked(model: &Model, ws: &mut Workspace, q: &[f64], out: &mut DMatrix<f64>) {
    let n = model.dof();
    for i in 0..n {
        let c = &model.cached[i];
        let (r, p) = c.transform(q[i]);
        ws.rot[i] = r;
        ws.pos[i] = p;
        ws.c_mass[i] = c.mass;
        ws.c_h[i] = c.h;
        ws.c_io[i] = c.io;
    }
    // Composite inertias, tip to base.
    for i in (1..n).rev() {
        let r = ws.rot[i];
        let p = ws.pos[i];
        let m = ws.c_mass[i];
        let rh = r * ws.c_h[i];
        let io = r * ws.c_io[i] * r.transpose()
            + (Matrix3::identity() * p.dot(&p) - p * p.transpose()) * m
            + Matrix3::identity() * (2.0 * p.dot(&rh))
            - rh * p.transpose()
            - p * rh.transpose();
        ws.c_mass[i - 1] += m;
        ws.c_h[i - 1] += rh + p * m;
        ws.c_io[i - 1] += io;
    }
    let z = Vector3::z();
    for i in 0..n {
        let h = ws.c_h[i];
        let kind_i = model.cached[i].kind;
        // Wrench (force f, moment nm) needed on composite body i for unit qdd_i.
        let (mut f, mut nm) = match kind_i {
            JointKind::Revolute => (
                Vector3::new(-h.y, h.x, 0.0),
                ws.c_io[i].column(2).into_owned(),
            ),
            JointKind::Prismatic => (z * ws.c_mass[i], Vector3::new(h.y, -h.x, 0.0)),
        };
        out[(i, i)] = project(kind_i, &f, &nm);
        let mut j = i;
        while j > 0 {
            let rf = ws.rot[j] * f;
            nm = ws.rot[j] * nm + ws.pos[j].cross(&rf);
            f = rf;
            j -= 1;
            let v = project(model.cached[j].kind, &f, &nm);
            out[(i, j)] = v;
            out[(j, i)] = v;
        }
    }
}

#[inline(always)]
fn project(kind: JointKind, f: &Vector3<f64>, m: &Vector3<f64>) -> f64 {
    match kind {
        JointKind::Revolute => m.z,
        JointKind::Prismatic => f.z,
    }
}
