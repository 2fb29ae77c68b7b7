//! Recursive Newton-Euler inverse dynamics (thesis Algorithm 2, in the corrected form of
//! Craig / Featherstone; see `docs/algorithms.md`, "Rigid-body dynamics").
//!
//! Quantities are propagated in body coordinates with 3-vectors. With `R_i`, `p_i` the
//! rotation and origin of body `i` in body `i-1`, `z` the joint axis (body z) and
//! `h_i = m_i c_i`, `I_i` the first moment and the inertia about the body origin:
//!
//! forward (base to tip), with `vd_0 = -g` so that gravity appears as a base acceleration:
//! ```text
//! w_i  = R_i^T w_{i-1} + z qd_i
//! wd_i = R_i^T wd_{i-1} + z qdd_i + (R_i^T w_{i-1}) x z qd_i
//! vd_i = R_i^T (vd_{i-1} + wd_{i-1} x p_i + w_{i-1} x (w_{i-1} x p_i))   (+ prismatic terms)
//! f_i  = m_i vd_i + wd_i x h_i + w_i x (w_i x h_i)
//! n_i  = I_i wd_i + w_i x (I_i w_i) + h_i x vd_i
//! ```
//! backward (tip to base):
//! ```text
//! f_i += R_{i+1} f_{i+1};   n_i += R_{i+1} n_{i+1} + p_{i+1} x (R_{i+1} f_{i+1})
//! tau_i = z . n_i (revolute) or z . f_i (prismatic)
//! ```

use nalgebra::Vector3;

use crate::error::{Result, check_len, check_result, check_vec};
use crate::model::{JointKind, Model};
use crate::workspace::Workspace;

/// Rigid-body inverse dynamics `tau = M(q) qdd + C(q, qd) qd + G(q)` (2.23) with the
/// model's gravity. No armature, no friction: see [`crate::inverse_dynamics`] for those.
///
/// Errors on wrong lengths or non-finite inputs (naming the argument and index), and on a
/// non-finite result (an overflow for finite but huge inputs, e.g. `qd = 1e200`:
/// [`crate::DynamicsError::NonFiniteResult`] naming `tau`). Never allocates.
pub fn rne(
    model: &Model,
    ws: &mut Workspace,
    q: &[f64],
    qd: &[f64],
    qdd: &[f64],
    tau: &mut [f64],
) -> Result<()> {
    let g = model.gravity_base;
    rne_checked(model, ws, q, qd, qdd, &g, tau)
}

/// [`rne`] with another gravity vector (world frame), e.g. zero for `C(q, qd) qd` or a
/// tilted base.
pub fn rne_with_gravity(
    model: &Model,
    ws: &mut Workspace,
    q: &[f64],
    qd: &[f64],
    qdd: &[f64],
    gravity: &Vector3<f64>,
    tau: &mut [f64],
) -> Result<()> {
    check_vec("gravity", gravity.as_slice(), 3)?;
    let g = model.base().rotation.inverse_transform_vector(gravity);
    rne_checked(model, ws, q, qd, qdd, &g, tau)
}

fn rne_checked(
    model: &Model,
    ws: &mut Workspace,
    q: &[f64],
    qd: &[f64],
    qdd: &[f64],
    g_base: &Vector3<f64>,
    tau: &mut [f64],
) -> Result<()> {
    ws.check(model)?;
    let n = model.dof();
    check_vec("q", q, n)?;
    check_vec("qd", qd, n)?;
    check_vec("qdd", qdd, n)?;
    check_len("tau", tau.len(), n)?;
    rne_unchecked(model, ws, q, qd, qdd, g_base, tau);
    check_result("tau", tau)
}

/// The algorithm itself; inputs already checked. `g_base` is gravity in the base frame.
#[inline]
pub(crate) fn rne_unchecked(
    model: &Model,
    ws: &mut Workspace,
    q: &[f64],
    qd: &[f64],
    qdd: &[f64],
    g_base: &Vector3<f64>,
    tau: &mut [f64],
) {
    forward_pass(model, ws, q, qd, qdd, g_base, true);
    backward_pass(model, ws, tau);
}

/// Forward (base to tip) recursion: fills `ws.rot`, `ws.pos` (body transforms), `ws.w`,
/// `ws.wd`, `ws.vd` (angular velocity, angular acceleration and linear acceleration of the
/// body origin, body coordinates, gravity included as `vd_0 = -g`) and, when `wrenches`
/// is set, `ws.f`, `ws.m` (each body's own wrench at its origin).
#[inline]
pub(crate) fn forward_pass(
    model: &Model,
    ws: &mut Workspace,
    q: &[f64],
    qd: &[f64],
    qdd: &[f64],
    g_base: &Vector3<f64>,
    wrenches: bool,
) {
    let n = model.dof();
    let z = Vector3::z();
    let mut w_prev = Vector3::zeros();
    let mut wd_prev = Vector3::zeros();
    let mut vd_prev = -g_base;
    for i in 0..n {
        let c = &model.cached[i];
        let (r, p) = c.transform(q[i]);
        let w_in = r.tr_mul(&w_prev);
        let wd_in = r.tr_mul(&wd_prev);
        let mut vd = r.tr_mul(&(vd_prev + wd_prev.cross(&p) + w_prev.cross(&w_prev.cross(&p))));
        let (w, wd) = match c.kind {
            JointKind::Revolute => (
                w_in + z * qd[i],
                // (R^T w_{i-1}) x z qd = [w_y qd, -w_x qd, 0]
                wd_in + Vector3::new(w_in.y * qd[i], -w_in.x * qd[i], qdd[i]),
            ),
            JointKind::Prismatic => {
                vd += w_in.cross(&z) * (2.0 * qd[i]) + z * qdd[i];
                (w_in, wd_in)
            }
        };
        if wrenches {
            ws.f[i] = vd * c.mass + wd.cross(&c.h) + w.cross(&w.cross(&c.h));
            let iw = c.io * w;
            ws.m[i] = c.io * wd + w.cross(&iw) + c.h.cross(&vd);
        }
        ws.rot[i] = r;
        ws.pos[i] = p;
        ws.w[i] = w;
        ws.wd[i] = wd;
        ws.vd[i] = vd;
        w_prev = w;
        wd_prev = wd;
        vd_prev = vd;
    }
}

/// Backward (tip to base) recursion: accumulates the body wrenches `ws.f`, `ws.m` and
/// projects them on the joint axes.
#[inline]
fn backward_pass(model: &Model, ws: &mut Workspace, tau: &mut [f64]) {
    let n = model.dof();
    let mut f_next = Vector3::zeros();
    let mut m_next = Vector3::zeros();
    for i in (0..n).rev() {
        let mut f = ws.f[i];
        let mut m = ws.m[i];
        if i + 1 < n {
            let r = &ws.rot[i + 1];
            let rf = r * f_next;
            f += rf;
            m += r * m_next + ws.pos[i + 1].cross(&rf);
        }
        tau[i] = match model.cached[i].kind {
            JointKind::Revolute => m.z,
            JointKind::Prismatic => f.z,
        };
        f_next = f;
        m_next = m;
    }
}

/// RNE with zero joint acceleration, and zero velocity when `qd` is `None`: the bias
/// `C(q, qd) qd + G(q)` (or `C qd` with zero gravity), or the gravity load `G(q)`.
/// Borrows the workspace's zero vector; inputs already checked.
#[inline]
pub(crate) fn rne_zero_acceleration_unchecked(
    model: &Model,
    ws: &mut Workspace,
    q: &[f64],
    qd: Option<&[f64]>,
    g_base: &Vector3<f64>,
    out: &mut [f64],
) {
    let zeros = std::mem::take(&mut ws.zeros);
    rne_unchecked(
        model,
        ws,
        q,
        qd.unwrap_or(zeros.as_slice()),
        zeros.as_slice(),
        g_base,
        out,
    );
    ws.zeros = zeros;
}
