//! Forward dynamics: `qdd = M(q)^-1 (tau - C(q, qd) qd - G(q))`, by CRBA and an in-place
//! Cholesky factorisation of the workspace's matrix buffer (no allocation).

use nalgebra::DMatrix;

use crate::crba::{add_armature, crba_unchecked};
use crate::error::{DynamicsError, Result, check_len, check_result, check_vec};
use crate::model::Model;
use crate::rne::rne_zero_acceleration_unchecked;
use crate::terms::refuse_gravity_only;
use crate::workspace::Workspace;

/// Rigid-body forward dynamics (no armature, no friction).
///
/// Errors on wrong lengths, non-finite `q`, `qd` or `tau` (naming the argument and
/// index), a mass matrix that is not positive definite, and a non-finite result
/// ([`DynamicsError::NonFiniteResult`] naming `qdd`: finite inputs so large that the
/// computation overflows). Never allocates.
pub fn forward_dynamics(
    model: &Model,
    ws: &mut Workspace,
    q: &[f64],
    qd: &[f64],
    tau: &[f64],
    qdd: &mut [f64],
) -> Result<()> {
    fd(model, ws, q, qd, tau, qdd, false)
}

/// Forward dynamics of the full model, the inverse of [`crate::inverse_dynamics`]: the
/// armature `G^2 J_m` joins M(q) and the friction torque (2.26) opposes the motion.
/// As the Robotics Toolbox's `accel()`.
pub fn forward_dynamics_full(
    model: &Model,
    ws: &mut Workspace,
    q: &[f64],
    qd: &[f64],
    tau: &[f64],
    qdd: &mut [f64],
) -> Result<()> {
    fd(model, ws, q, qd, tau, qdd, true)
}

fn fd(
    model: &Model,
    ws: &mut Workspace,
    q: &[f64],
    qd: &[f64],
    tau: &[f64],
    qdd: &mut [f64],
    full: bool,
) -> Result<()> {
    refuse_gravity_only(model, "forward dynamics")?;
    ws.check(model)?;
    let n = model.dof();
    check_vec("q", q, n)?;
    check_vec("qd", qd, n)?;
    check_vec("tau", tau, n)?;
    check_len("qdd", qdd.len(), n)?;
    // Right-hand side tau - (C qd + G) (- friction) into qdd, then solve M qdd = rhs.
    bias_unchecked(model, ws, q, qd, qdd);
    for i in 0..n {
        let fr = if full {
            model.joints()[i].drive.friction_torque(qd[i])
        } else {
            0.0
        };
        qdd[i] = tau[i] - qdd[i] - fr;
    }
    solve_mass_unchecked(model, ws, q, qdd, full)?;
    check_result("qdd", qdd)
}

/// `C(q, qd) qd + G(q)` into `out`; inputs already checked.
#[inline]
pub(crate) fn bias_unchecked(
    model: &Model,
    ws: &mut Workspace,
    q: &[f64],
    qd: &[f64],
    out: &mut [f64],
) {
    rne_zero_acceleration_unchecked(model, ws, q, Some(qd), &model.gravity_base, out);
}

/// Solves `M(q) x = rhs` in place (with the armature on the diagonal when `armature`),
/// by CRBA and Cholesky in the workspace's matrix buffer; inputs already checked.
pub(crate) fn solve_mass_unchecked(
    model: &Model,
    ws: &mut Workspace,
    q: &[f64],
    rhs: &mut [f64],
    armature: bool,
) -> Result<()> {
    let mut m = std::mem::take(&mut ws.mass);
    crba_unchecked(model, ws, q, &mut m);
    if armature {
        add_armature(model, &mut m);
    }
    let res = cholesky_in_place(&mut m).map(|()| cholesky_solve_in_place(&m, rhs));
    ws.mass = m;
    res
}

/// Overwrites the lower triangle of the symmetric matrix `a` with its Cholesky factor
/// `L` (`a = L L^T`). Errors if `a` is not positive definite.
pub(crate) fn cholesky_in_place(a: &mut DMatrix<f64>) -> Result<()> {
    let n = a.nrows();
    for j in 0..n {
        let mut d = a[(j, j)];
        for k in 0..j {
            d -= a[(j, k)] * a[(j, k)];
        }
        if d.is_nan() || d <= 0.0 || d.is_infinite() {
            return Err(DynamicsError::SingularMassMatrix { pivot: j, value: d });
        }
        let d = d.sqrt();
        a[(j, j)] = d;
        for i in j + 1..n {
            let mut s = a[(i, j)];
            for k in 0..j {
                s -= a[(i, k)] * a[(j, k)];
            }
            a[(i, j)] = s / d;
        }
    }
    Ok(())
}

/// Solves `L L^T x = b` in place, `L` in the lower triangle of `l`.
pub(crate) fn cholesky_solve_in_place(l: &DMatrix<f64>, b: &mut [f64]) {
    let n = l.nrows();
    for i in 0..n {
        let mut s = b[i];
        for k in 0..i {
            s -= l[(i, k)] * b[k];
        }
        b[i] = s / l[(i, i)];
    }
    for i in (0..n).rev() {
        let mut s = b[i];
        for k in i + 1..n {
            s -= l[(k, i)] * b[k];
        }
        b[i] = s / l[(i, i)];
    }
}

/// Solves `M(q) x = rhs` in place: `rhs` becomes `M(q)^-1 rhs`, with the armature
/// `G^2 J_m` on the diagonal when `with_armature` (the full model's inertia). Used by the
/// adaptive law (3.2), which needs `M^-1 e`. Never allocates.
pub fn solve_mass(
    model: &Model,
    ws: &mut Workspace,
    q: &[f64],
    rhs: &mut [f64],
    with_armature: bool,
) -> Result<()> {
    ws.check(model)?;
    let n = model.dof();
    check_vec("q", q, n)?;
    check_vec("rhs", rhs, n)?;
    solve_mass_unchecked(model, ws, q, rhs, with_armature)?;
    check_result("M^-1 rhs", rhs)
}
