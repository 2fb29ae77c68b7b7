//! The linear-in-parameters form of the inverse dynamics (2.24):
//! `tau = Y(q, qd, qdd) theta`, for the adaptive controller (thesis 3.1) and for
//! parameter identification.
//!
//! # Parameter vector
//!
//! For a model with `n` joints, `theta` has [`n_parameters`] `= 14 n` entries:
//!
//! ```text
//! theta = [ pi_0, pi_1, ..., pi_{n-1},  d_0, d_1, ..., d_{n-1} ]
//! pi_j  = [m, m c_x, m c_y, m c_z, I_xx, I_xy, I_yy, I_xz, I_yz, I_zz]   (10 per link)
//! d_i   = [G^2 J_m, G^2 B_m, |G| Tc+, |G| Tc-]                          (4 per joint)
//! ```
//!
//! * `pi_j` are the standard inertial parameters of body `j` in Pinocchio's order
//!   ([`Inertial::parameters`]): mass, first moment `m c` and the inertia tensor about the
//!   **body-frame origin** (not about the centre of mass). The dynamics is linear in these,
//!   not in `c` or the inertia about the COM.
//! * `d_i` are the joint-side drive parameters of [`crate::drive`]: armature
//!   `G^2 J_m` (multiplies `qdd_i`), viscous friction `G^2 B_m` (multiplies `qd_i`), and the
//!   two Coulomb levels `|G| Tc+` (active for `qd_i > 0`) and `|G| Tc-` (`<= 0`, active for
//!   `qd_i < 0`; both inactive at `qd_i == 0`).
//!
//! With this `theta`, `Y theta` equals [`crate::inverse_dynamics`] (rigid body, armature
//! and friction) to rounding, and the first `10 n` columns times `pi` equal [`crate::rne()`].
//!
//! # Frame convention
//!
//! The inertial parameters are expressed in the **internal body frames** of
//! [`crate::model`], whose z axis is the joint axis — the same frames as
//! [`crate::JointSpec::inertial`]. For a model built from a standard-DH table this body
//! frame is frame `{i-1}` rotated by `q_i` about `z_{i-1}` (translated along it for a
//! prismatic joint), **not** the DH frame `{i}` in which the Robotics Toolbox states the
//! link's COM and inertia; for a URDF model it is the joint frame, not the link's
//! `<inertial>` frame. `Y` and `theta` ([`parameters`], [`Model::with_parameters`]) always
//! use the same frames, so `Y theta` is consistent; only when comparing individual
//! parameters with a DH table must they be moved with [`Inertial::transformed`] and the
//! link frame ([`crate::JointSpec::link_frame`]).
//!
//! # Algorithm
//!
//! The body wrench at the origin of body `j` (see [`mod@crate::rne`]) is linear in `pi_j`:
//!
//! ```text
//! f_j = m vd + (S(wd) + S(w) S(w)) h
//! n_j = (L(wd) + S(w) L(w)) I - S(vd) h          with I v = L(v) [Ixx Ixy Iyy Ixz Iyz Izz]^T
//! ```
//!
//! which gives a 6 x 10 wrench regressor per body from one forward pass. The backward
//! pass carries every body's block to the joints below it with
//! `f' = R f`, `n' = R n + p x (R f)` and reads `tau_i = z . n` (revolute) or `z . f`
//! (prismatic) — `O(n^2)` work. The drive columns are `qdd_i`, `qd_i`, `1(qd_i > 0)`,
//! `1(qd_i < 0)`. Nothing is allocated: the blocks live in the workspace.

use nalgebra::{DMatrix, Matrix3, Vector3};

use crate::error::{
    DynamicsError, Num, Result, check_len, check_result_matrix, check_shape, check_vec, invalid,
};
use crate::inertial::{Inertial, InertialFault, N_INERTIAL_PARAMETERS};
use crate::limits::{MAX_EXTENT, MAX_JOINT_TORQUE, MAX_JOINT_VISCOUS, MAX_LINK_INERTIA};
use crate::model::{JointKind, Model};
use crate::rne::forward_pass;
use crate::terms::refuse_gravity_only;
use crate::workspace::Workspace;

/// Number of inertial parameters per link in `theta` (mass, first moment, inertia about
/// the body origin; see the [module documentation](self)).
pub const PARAMS_PER_LINK: usize = N_INERTIAL_PARAMETERS;

/// Number of drive parameters per joint in `theta`: armature `G^2 J_m`, viscous
/// `G^2 B_m`, Coulomb `|G| Tc+` and `|G| Tc-`.
pub const DRIVE_PARAMS_PER_JOINT: usize = 4;

/// Total number of parameters `r = 14 n` of the regressor form (2.24) for `model`: the
/// `10 n` inertial parameters of all links followed by the `4 n` drive parameters.
#[inline]
pub fn n_parameters(model: &Model) -> usize {
    (PARAMS_PER_LINK + DRIVE_PARAMS_PER_JOINT) * model.dof()
}

/// Writes the parameter vector `theta` of (2.24) for `model` (layout and frames in the
/// [module documentation](self)): the 10 inertial parameters of every link in its body
/// frame, then `[G^2 J_m, G^2 B_m, |G| Tc+, |G| Tc-]` for every joint.
///
/// Errors if `theta.len() != 14 n`. Never allocates.
pub fn parameters(model: &Model, theta: &mut [f64]) -> Result<()> {
    let n = model.dof();
    check_len("theta", theta.len(), n_parameters(model))?;
    let (inertial, drive) = theta.split_at_mut(PARAMS_PER_LINK * n);
    for ((j, pi), d) in model
        .joints()
        .iter()
        .zip(inertial.chunks_exact_mut(PARAMS_PER_LINK))
        .zip(drive.chunks_exact_mut(DRIVE_PARAMS_PER_JOINT))
    {
        pi.copy_from_slice(&j.inertial.parameters());
        let [cp, cn] = j.drive.joint_coulomb();
        d.copy_from_slice(&[j.drive.armature(), j.drive.joint_viscous(), cp, cn]);
    }
    Ok(())
}

/// The regressor matrix `Y(q, qd, qdd)` of (2.24), `n x 14 n`, such that `Y theta`
/// (with `theta` from [`parameters`]) equals [`crate::inverse_dynamics`]`(q, qd, qdd)` —
/// rigid-body torque `M qdd + C qd + G` (2.23), armature and friction (2.26) — to
/// rounding. `Y` depends on the kinematics (and gravity) of the model only, not on its
/// inertial or drive parameters.
///
/// Column `10 j + k` is the torque due to inertial parameter `k` of link `j` (zero in
/// rows `i > j`); column `10 n + 4 i + {0, 1, 2, 3}` has `qdd_i`, `qd_i`, `1(qd_i > 0)`,
/// `1(qd_i < 0)` in row `i` and zeros elsewhere. Parameters are in the internal body
/// frames (see the [module documentation](self)).
///
/// Errors on wrong lengths, non-finite inputs, a non-finite entry of `Y` (an overflow,
/// [`DynamicsError::NonFiniteResult`]), a `y` that is not `n x 14 n`, a workspace
/// of another model, and a gravity-only model ([`Model::gravity_only`]), whose
/// `inverse_dynamics` ignores `qd` and `qdd` and so is a different function. Never
/// allocates.
pub fn regressor(
    model: &Model,
    ws: &mut Workspace,
    q: &[f64],
    qd: &[f64],
    qdd: &[f64],
    y: &mut DMatrix<f64>,
) -> Result<()> {
    ws.check(model)?;
    refuse_gravity_only(model, "regressor")?;
    let n = model.dof();
    check_vec("q", q, n)?;
    check_vec("qd", qd, n)?;
    check_vec("qdd", qdd, n)?;
    check_shape("y", y.shape(), n, n_parameters(model))?;
    check_shape(
        "workspace.wrench_reg",
        ws.wrench_reg.shape(),
        6,
        PARAMS_PER_LINK * n,
    )?;

    let g = model.gravity_base;
    forward_pass(model, ws, q, qd, qdd, &g, false);
    y.fill(0.0);

    let wr = &mut ws.wrench_reg;
    for i in (0..n).rev() {
        // The block of body i, in body-i coordinates.
        body_wrench_regressor(wr, PARAMS_PER_LINK * i, &ws.w[i], &ws.wd[i], &ws.vd[i]);
        // Blocks of bodies j >= i are now in body-i coordinates: project on the axis.
        let row = match model.cached[i].kind {
            JointKind::Revolute => 5,
            JointKind::Prismatic => 2,
        };
        for c in PARAMS_PER_LINK * i..PARAMS_PER_LINK * n {
            y[(i, c)] = wr[(row, c)];
        }
        // Carry them to body i-1: f' = R f, n' = R n + p x (R f).
        if i > 0 {
            let r = &ws.rot[i];
            let p = &ws.pos[i];
            for c in PARAMS_PER_LINK * i..PARAMS_PER_LINK * n {
                let f = Vector3::new(wr[(0, c)], wr[(1, c)], wr[(2, c)]);
                let m = Vector3::new(wr[(3, c)], wr[(4, c)], wr[(5, c)]);
                let rf = r * f;
                let rm = r * m + p.cross(&rf);
                set_column(wr, c, &rf, &rm);
            }
        }
    }

    // Drive columns (2.26), (2.29): armature, viscous, Coulomb + and -.
    let base = PARAMS_PER_LINK * n;
    for i in 0..n {
        let c = base + DRIVE_PARAMS_PER_JOINT * i;
        y[(i, c)] = qdd[i];
        y[(i, c + 1)] = qd[i];
        y[(i, c + 2)] = if qd[i] > 0.0 { 1.0 } else { 0.0 };
        y[(i, c + 3)] = if qd[i] < 0.0 { 1.0 } else { 0.0 };
    }
    check_result_matrix("Y", y)
}

#[inline(always)]
fn set_column(wr: &mut DMatrix<f64>, c: usize, f: &Vector3<f64>, m: &Vector3<f64>) {
    wr[(0, c)] = f.x;
    wr[(1, c)] = f.y;
    wr[(2, c)] = f.z;
    wr[(3, c)] = m.x;
    wr[(4, c)] = m.y;
    wr[(5, c)] = m.z;
}

/// Writes the 6 x 10 body wrench regressor (rows `[f; n]` at the body origin, body
/// coordinates) into columns `col..col + 10` of `wr`, so that the block times the
/// body's 10 parameters is `f = m vd + wd x h + w x (w x h)`,
/// `n = I wd + w x (I w) + h x vd`.
#[inline]
fn body_wrench_regressor(
    wr: &mut DMatrix<f64>,
    col: usize,
    w: &Vector3<f64>,
    wd: &Vector3<f64>,
    vd: &Vector3<f64>,
) {
    let zero = Vector3::zeros();
    // Mass: f = vd, n = 0.
    set_column(wr, col, vd, &zero);
    // First moment h = e_k: f = wd x e_k + w x (w x e_k), n = e_k x vd.
    for k in 0..3 {
        let e = Vector3::ith(k, 1.0);
        let f = wd.cross(&e) + w.cross(&w.cross(&e));
        let m = e.cross(vd);
        set_column(wr, col + 1 + k, &f, &m);
    }
    // Inertia about the origin, basis of symmetric matrices in the order
    // [Ixx, Ixy, Iyy, Ixz, Iyz, Izz]: f = 0, n = E wd + w x (E w).
    const IDX: [(usize, usize); 6] = [(0, 0), (0, 1), (1, 1), (0, 2), (1, 2), (2, 2)];
    for (k, &(a, b)) in IDX.iter().enumerate() {
        let mut e = Matrix3::zeros();
        e[(a, b)] = 1.0;
        e[(b, a)] = 1.0;
        let m = e * wd + w.cross(&(e * w));
        set_column(wr, col + 4 + k, &zero, &m);
    }
}

impl Model {
    /// The same model with the parameters `theta` of (2.24) (layout and frames in the
    /// [`crate::regressor`] module documentation; the inverse of
    /// [`crate::regressor::parameters`]). Kinematics, limits, motors and gear ratios are
    /// kept; the motor-side drive values are recovered through the kept gear ratio `G`:
    /// `J_m = theta_a / G^2`, `B_m = theta_v / G^2`, `Tc = [theta_c+ / |G|, theta_c- / |G|]`.
    ///
    /// Used by the adaptive controller to turn an estimate into a model. A physically
    /// invalid `theta` is an error naming the offending entries, e.g. `theta[20]` for a
    /// negative mass of link 2, `theta[24..30]` for an inertia about the body origin that is
    /// not positive semi-definite, `theta[20..30]` when the inertia about the centre of mass
    /// `I_o - m S(c)^T S(c)` is not (a first moment too large for the inertia), `theta[62]`
    /// for a negative `Tc+` of joint 0 of a 6-joint robot. The result must be as
    /// physical as any robot file (see [`crate::limits`]): a mass above `MAX_LINK_MASS`,
    /// a centre of mass beyond `MAX_EXTENT`, an inertia about the centre of mass that
    /// breaks the triangle inequality (for a link with mass) or exceeds
    /// `MAX_LINK_INERTIA`, and drive values above the joint-side bounds are refused too
    /// (the in-place [`Model::try_set_parameters`] for adaptive estimates applies all
    /// but the triangle inequality). Errors also on a wrong length or non-finite entries.
    pub fn with_parameters(&self, theta: &[f64]) -> Result<Model> {
        let n = self.dof();
        check_vec("theta", theta, crate::regressor::n_parameters(self))?;
        let mut spec = self.spec().clone();
        let (inertial, drive) = theta.split_at(PARAMS_PER_LINK * n);
        for (i, ((j, pi), d)) in spec
            .joints
            .iter_mut()
            .zip(inertial.chunks_exact(PARAMS_PER_LINK))
            .zip(drive.chunks_exact(DRIVE_PARAMS_PER_JOINT))
            .enumerate()
        {
            let k = PARAMS_PER_LINK * i;
            let who = format!("link {i} ({})", j.name);
            if pi[0] < 0.0 {
                return Err(invalid(
                    format!("theta[{k}]"),
                    format!("mass of {who} must be >= 0, got {}", Num(pi[0])),
                ));
            }
            if pi[0] == 0.0 && pi[1..4].iter().any(|&v| v != 0.0) {
                return Err(invalid(
                    format!("theta[{}..{}]", k + 1, k + 4),
                    format!("first moment of {who} must be zero when its mass is zero"),
                ));
            }
            let io = Matrix3::new(
                pi[4], pi[5], pi[7], pi[5], pi[6], pi[8], pi[7], pi[8], pi[9],
            );
            let min = io.symmetric_eigenvalues().min();
            if min < -1e-12 * io.abs().max().max(1.0) {
                return Err(invalid(
                    format!("theta[{}..{}]", k + 4, k + 10),
                    format!(
                        "inertia of {who} about its body origin is not positive \
                         semi-definite (smallest eigenvalue {min:e})"
                    ),
                ));
            }
            let mut p = [0.0; PARAMS_PER_LINK];
            p.copy_from_slice(pi);
            let body = Inertial::from_parameters_unvalidated(&p).ok_or_else(|| {
                invalid(
                    format!("theta[{}..{}]", k + 1, k + 4),
                    format!("first moment of {who} must be zero when its mass is zero"),
                )
            })?;
            if let Some(fault) = body.fault_with(MAX_EXTENT, true) {
                let reason = match fault.to_error(&who) {
                    DynamicsError::InvalidParameter { reason, .. } => reason,
                    other => other.to_string(),
                };
                return Err(match fault {
                    InertialFault::Mass(_) => {
                        invalid(format!("theta[{k}]"), format!("mass of {who} {reason}"))
                    }
                    InertialFault::Com { axis, .. } => invalid(
                        format!("theta[{}..{}]", k + 1, k + 4),
                        format!(
                            "first moment of {who} puts its centre of mass at coordinate \
                             {axis} = m c / m: {reason}"
                        ),
                    ),
                    InertialFault::NotPsd { .. } => invalid(
                        format!("theta[{k}..{}]", k + 10),
                        format!(
                            "inertia of {who} about its centre of mass (I_o - m S(c)^T S(c)) \
                             {reason}: first moment too large for the inertia"
                        ),
                    ),
                    _ => invalid(
                        format!("theta[{k}..{}]", k + 10),
                        format!(
                            "inertia of {who} about its centre of mass (I_o - m S(c)^T S(c)) \
                             {reason}"
                        ),
                    ),
                });
            }
            j.inertial = body;

            let kd = PARAMS_PER_LINK * n + DRIVE_PARAMS_PER_JOINT * i;
            let names = [
                ("armature G^2 J_m", MAX_LINK_INERTIA, "MAX_LINK_INERTIA"),
                ("viscous G^2 B_m", MAX_JOINT_VISCOUS, "MAX_JOINT_VISCOUS"),
                ("Coulomb |G| Tc+", MAX_JOINT_TORQUE, "MAX_JOINT_TORQUE"),
            ];
            for (o, (name, max, max_name)) in names.iter().enumerate() {
                if d[o] < 0.0 || d[o] > *max {
                    return Err(invalid(
                        format!("theta[{}]", kd + o),
                        format!(
                            "{name} of joint {i} ({}) must be >= 0 and <= {max:e} ({max_name}), \
                             got {}",
                            j.name,
                            Num(d[o])
                        ),
                    ));
                }
            }
            if d[3] > 0.0 || d[3] < -MAX_JOINT_TORQUE {
                return Err(invalid(
                    format!("theta[{}]", kd + 3),
                    format!(
                        "Coulomb |G| Tc- of joint {i} ({}) must be <= 0 and >= \
                         -{MAX_JOINT_TORQUE:e} (MAX_JOINT_TORQUE), got {}",
                        j.name,
                        Num(d[3])
                    ),
                ));
            }
            let g = j.drive.gear_ratio;
            let g2 = g * g;
            j.drive.motor_inertia = d[0] / g2;
            j.drive.viscous = d[1] / g2;
            j.drive.coulomb = [d[2] / g.abs(), d[3] / g.abs()];
        }
        Model::from_spec(spec)
    }
}

/// Whether parameter estimates ([`Model::try_set_parameters`],
/// [`link_parameters_valid`]) must satisfy the triangle inequality of principal moments;
/// see [`Model::try_set_parameters`] for why they need not. [`Model::with_parameters`]
/// always applies it (it builds a model through [`Model::from_spec`]).
const ESTIMATE_TRIANGLE: bool = false;

impl Model {
    /// Sets the parameters `theta` (the layout of [`parameters`]) in place, for an
    /// adaptive controller's estimated model, without allocating when `theta` is valid.
    ///
    /// Returns `false` and leaves the model unchanged when `theta` has the wrong length, a
    /// non-finite value, or is not a valid estimate: negative mass or one above
    /// `MAX_LINK_MASS`, a centre of mass beyond `MAX_EXTENT`, inertia not positive
    /// semi-definite about the origin or the centre of mass or above
    /// `MAX_LINK_INERTIA`, negative armature, viscous or `Tc+`, positive `Tc-`, or drive
    /// values above the joint-side bounds of [`crate::limits`];
    /// [`Model::with_parameters`] reports which entry is wrong.
    ///
    /// Unlike [`Model::with_parameters`] and [`Model::from_spec`], an *estimate* is not
    /// held to the triangle inequality of principal moments: the adaptive law (thesis
    /// 3.1) projects onto the set above, and the shipped PUMA 560 already sits at the
    /// edge of the triangle tolerance (its link 3), so enforcing it here freezes links
    /// the law must move (on the controller's adaptive test scenario the rejected updates
    /// rose by 19 % and the tracking error tripled). Such an estimate is still finite,
    /// bounded and positive semi-definite everywhere, so every algorithm stays finite;
    /// only re-validating it (serialising and loading it, or an edit such as
    /// [`Model::with_payload`]) may refuse it.
    pub fn try_set_parameters(&mut self, theta: &[f64]) -> bool {
        let n = self.dof();
        if theta.len() != n_parameters(self) || theta.iter().any(|v| !v.is_finite()) {
            return false;
        }
        let decode = |model: &Model, i: usize| -> Option<(Inertial, crate::drive::Drive)> {
            let p = &theta[PARAMS_PER_LINK * i..PARAMS_PER_LINK * (i + 1)];
            let d = &theta[PARAMS_PER_LINK * n + DRIVE_PARAMS_PER_JOINT * i..]
                [..DRIVE_PARAMS_PER_JOINT];
            if !drive_parameters_valid(d) {
                return None;
            }
            let inertial = link_from_parameters(p)?;
            let mut drive = model.joints()[i].drive;
            let g = drive.gear_ratio;
            drive.motor_inertia = d[0] / (g * g);
            drive.viscous = d[1] / (g * g);
            drive.coulomb = [d[2] / g.abs(), d[3] / g.abs()];
            Some((inertial, drive))
        };
        if (0..n).any(|i| decode(self, i).is_none()) {
            return false;
        }
        for i in 0..n {
            if let Some((inertial, drive)) = decode(self, i) {
                self.set_joint_dynamics_unchecked(i, inertial, drive);
            }
        }
        true
    }
}

/// The body described by 10 inertial parameters (layout of [`Inertial::parameters`]),
/// or `None` if they are not physically valid (negative mass, a first moment without
/// mass, inertia not positive semi-definite about the origin or the centre of mass).
/// Allocates nothing when they are valid.
fn link_from_parameters(p: &[f64]) -> Option<Inertial> {
    if p.len() != PARAMS_PER_LINK || p.iter().any(|v| !v.is_finite()) {
        return None;
    }
    let io = Matrix3::new(p[4], p[5], p[7], p[5], p[6], p[8], p[7], p[8], p[9]);
    let tol = 1e-12 * io.abs().max().max(1.0);
    if p[0] < 0.0 || io.symmetric_eigenvalues().min() < -tol {
        return None;
    }
    let mut a = [0.0; PARAMS_PER_LINK];
    a.copy_from_slice(p);
    // The inertia about the centre of mass (parallel-axis theorem backwards) must be
    // positive semi-definite, and every bound of `crate::limits` holds; the triangle
    // inequality is not applied to estimates (see `Model::try_set_parameters`).
    Inertial::from_parameters_unvalidated(&a)
        .filter(|b| b.fault_with(MAX_EXTENT, ESTIMATE_TRIANGLE).is_none())
}

/// Whether 10 inertial parameters describe a valid estimate of a body by the rules of
/// [`Model::try_set_parameters`] (every rule of [`crate::Inertial::validate`] except the
/// triangle inequality); for adaptive laws that project link by link. Allocates
/// nothing.
pub fn link_parameters_valid(p: &[f64]) -> bool {
    link_from_parameters(p).is_some()
}

/// Whether 4 drive parameters `[armature, viscous, Tc+, Tc-]` are valid: finite,
/// the first three `>= 0`, `Tc- <= 0`, and within the joint-side bounds of
/// [`crate::limits`] (`MAX_LINK_INERTIA`, `MAX_JOINT_VISCOUS`, `MAX_JOINT_TORQUE`).
pub fn drive_parameters_valid(d: &[f64]) -> bool {
    d.len() == DRIVE_PARAMS_PER_JOINT
        && d.iter().all(|v| v.is_finite())
        && (0.0..=MAX_LINK_INERTIA).contains(&d[0])
        && (0.0..=MAX_JOINT_VISCOUS).contains(&d[1])
        && (0.0..=MAX_JOINT_TORQUE).contains(&d[2])
        && (-MAX_JOINT_TORQUE..=0.0).contains(&d[3])
}
