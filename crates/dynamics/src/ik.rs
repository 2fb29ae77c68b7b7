//! Numerical inverse kinematics (thesis Algorithm 1), position-only and full-pose.
//!
//! Algorithm 1 iterates `q <- q + J^-1(q) dT` (the differential IK relation (2.9)) until
//! the tool error is below a threshold. `J^-1` does not exist at singularities and for
//! non-square Jacobians (position-only targets, redundant arms), so this implementation
//! uses damped least squares (Levenberg-Marquardt):
//!
//! ```text
//! dq = J^T (J J^T + lambda^2 I)^-1 e                   (2.9), damped
//! e  = [p_ref - p ; log(R_ref R^T)]                    world frame, axis-angle
//! ```
//!
//! with the rows of `e` and `J` restricted to the 3 position rows for
//! [`IkTarget::Position`]. `lambda^2` adapts every iteration: a step is tried, kept only
//! if it lowers `|e|`, and then `lambda^2` shrinks tenfold (towards Gauss-Newton, i.e. the
//! thesis' `J^-1`, for fast final convergence); a step that does not lower `|e|` is
//! rejected and `lambda^2` grows tenfold (towards a short gradient step, which is what keeps
//! the iteration stable near singularities). Each step is clamped to
//! [`IkOptions::max_step`] radians and, when [`IkOptions::respect_limits`] is set, into the
//! joint limits; a joint that rests on a limit and would be pushed past it is locked for
//! that step, so the other joints take over the motion.
//!
//! Failure is reported, never hidden: when the tolerances are not met within
//! [`IkOptions::max_iterations`] steps, or when even heavily damped steps can no longer
//! lower the error (a local minimum, an unreachable target, or a target reachable only
//! outside the joint limits), the result is [`DynamicsError::IkNotConverged`].
//!
//! After the [`Workspace`] is made, [`inverse_kinematics`] performs no heap allocation:
//! it works in the workspace's Jacobian, 6 x 6 and joint buffers, the caller's `q_out`
//! (the iterate) and fixed-size stack vectors.
//!
//! ```
//! use invdyn_dynamics::ik::{IkOptions, IkTarget, inverse_kinematics};
//! use invdyn_dynamics::{Model, Workspace, forward_kinematics};
//!
//! let model = Model::load("puma560")?;
//! let mut ws = Workspace::new(&model);
//! let q_goal = [0.3, 0.9, -2.4, 0.2, 0.7, -0.4];
//! let target = IkTarget::Pose(forward_kinematics(&model, &mut ws, &q_goal)?);
//! let q_init = [0.4, 0.8, -2.3, 0.1, 0.8, -0.3];
//! let mut q = [0.0; 6];
//! let sol = inverse_kinematics(&model, &mut ws, &target, &q_init, &IkOptions::default(), &mut q)?;
//! assert!(sol.position_error <= 1e-12 && sol.orientation_error <= 1e-12);
//! # Ok::<(), invdyn_dynamics::DynamicsError>(())
//! ```

use nalgebra::{DMatrix, DVector, Isometry3, Matrix3, Vector3, Vector6};
use serde::{Deserialize, Serialize};

use crate::error::{DynamicsError, Num, Result, check_len, check_vec, invalid};
use crate::forward::{cholesky_in_place, cholesky_solve_in_place};
use crate::kinematics::forward_kinematics_and_jacobian;
use crate::limits::MAX_IK_ITERATIONS;
use crate::model::Model;
use crate::workspace::Workspace;

/// What the tool (end-effector) frame must reach, in world coordinates.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub enum IkTarget {
    /// Only the tool origin `p_ref` (m); the orientation is free (3 task rows).
    Position(Vector3<f64>),
    /// The full tool pose `(R_ref, p_ref)` of Algorithm 1 (6 task rows).
    Pose(Isometry3<f64>),
}

impl IkTarget {
    /// The target position of the tool origin (m, world frame).
    pub fn position(&self) -> Vector3<f64> {
        match self {
            IkTarget::Position(p) => *p,
            IkTarget::Pose(iso) => iso.translation.vector,
        }
    }

    /// Number of task-space rows: 3 for [`IkTarget::Position`], 6 for [`IkTarget::Pose`].
    pub fn rows(&self) -> usize {
        match self {
            IkTarget::Position(_) => 3,
            IkTarget::Pose(_) => 6,
        }
    }
}

/// Settings of [`inverse_kinematics`]; every field has a default (serde fills in
/// missing ones).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct IkOptions {
    /// Maximum number of damped least-squares steps (tried steps, kept or rejected).
    /// At least 1 and at most [`crate::limits::MAX_IK_ITERATIONS`].
    pub max_iterations: usize,
    /// Convergence threshold on `|p_ref - p|` (m); positive.
    pub position_tolerance: f64,
    /// Convergence threshold on the rotation angle of `R_ref R^T` (rad); positive.
    /// Ignored for [`IkTarget::Position`].
    pub orientation_tolerance: f64,
    /// Initial damping `lambda` of the damped least squares (2.9); positive. It adapts
    /// during the iteration between `1e-6 * damping` and `1e6 * damping`
    /// (Levenberg-Marquardt).
    pub damping: f64,
    /// Largest joint change per step (rad, or m for prismatic joints), infinity norm;
    /// a longer step is scaled down as a whole, keeping its direction. Positive.
    pub max_step: f64,
    /// Keep every iterate (and so the solution) within the joint limits; an initial guess
    /// outside them is first clamped into them.
    pub respect_limits: bool,
}

impl Default for IkOptions {
    /// 200 steps, 1e-12 m and 1e-12 rad tolerances, initial damping 1e-3, steps of at
    /// most 0.5 rad, joint limits respected.
    fn default() -> Self {
        Self {
            max_iterations: 200,
            position_tolerance: 1e-12,
            orientation_tolerance: 1e-12,
            damping: 1e-3,
            max_step: 0.5,
            respect_limits: true,
        }
    }
}

impl IkOptions {
    /// Checks every field; the error names the offending one (`options.<field>`).
    pub fn validate(&self) -> Result<()> {
        if self.max_iterations == 0 || self.max_iterations > MAX_IK_ITERATIONS {
            return Err(invalid(
                "options.max_iterations",
                format!(
                    "must be in 1..={MAX_IK_ITERATIONS} (MAX_IK_ITERATIONS), got {}",
                    self.max_iterations
                ),
            ));
        }
        let positive = |field: &'static str, v: f64| {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(invalid(
                    field,
                    format!("must be positive and finite, got {}", Num(v)),
                ))
            }
        };
        positive("options.position_tolerance", self.position_tolerance)?;
        positive("options.orientation_tolerance", self.orientation_tolerance)?;
        positive("options.damping", self.damping)?;
        positive("options.max_step", self.max_step)?;
        Ok(())
    }
}

/// Outcome of a converged [`inverse_kinematics`] call.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct IkSolution {
    /// Damped least-squares steps tried (kept or rejected); 0 if `q_init` already met
    /// the tolerances.
    pub iterations: usize,
    /// Final `|p_ref - p|` (m).
    pub position_error: f64,
    /// Final rotation angle of `R_ref R^T` (rad); 0 for [`IkTarget::Position`].
    pub orientation_error: f64,
}

/// Numerical inverse kinematics (Algorithm 1) by adaptive damped least squares (2.9).
///
/// Starting from `q_init`, finds joint values `q_out` whose tool frame reaches `target`
/// within [`IkOptions::position_tolerance`] (and [`IkOptions::orientation_tolerance`] for
/// a [`IkTarget::Pose`]). Which of several IK solutions is found depends on `q_init`;
/// for position-only targets and redundant arms the damped least-squares step is the
/// minimum-norm joint motion, so the solution stays near `q_init`.
///
/// Errors:
/// - [`DynamicsError::WrongLength`] / [`DynamicsError::NonFinite`] for `q_init`,
///   `q_out`, `target.position` or `target.rotation` (a rotation quaternion that is not
///   unit within 1e-6 is [`DynamicsError::InvalidParameter`] `target.rotation`);
/// - [`DynamicsError::InvalidParameter`] naming `options.<field>` for bad options;
/// - [`DynamicsError::WorkspaceMismatch`] for a workspace of another model;
/// - [`DynamicsError::IkNotConverged`] when the tolerances are not reached (unreachable
///   target, target reachable only outside the limits, local minimum, too few
///   iterations). `q_out` then holds the best iterate found, with the reported errors.
///
/// Never allocates.
pub fn inverse_kinematics(
    model: &Model,
    ws: &mut Workspace,
    target: &IkTarget,
    q_init: &[f64],
    options: &IkOptions,
    q_out: &mut [f64],
) -> Result<IkSolution> {
    ws.check(model)?;
    let n = model.dof();
    check_vec("q_init", q_init, n)?;
    check_len("q_out", q_out.len(), n)?;
    options.validate()?;
    let goal = Goal::new(target)?;

    q_out.copy_from_slice(q_init);
    if options.respect_limits {
        clamp_into_limits(model, q_out);
    }
    // The buffers leave the workspace while the kinematics borrows it (no allocation:
    // `take` leaves empty matrices behind) and always go back.
    let mut s = Scratch {
        jac: std::mem::take(&mut ws.jac),
        q_trial: std::mem::take(&mut ws.q_ik),
        jjt: std::mem::take(&mut ws.jjt),
        err: std::mem::take(&mut ws.err6),
        y: std::mem::take(&mut ws.sol6),
    };
    let res = solve(model, ws, &goal, options, q_out, &mut s);
    ws.jac = s.jac;
    ws.q_ik = s.q_trial;
    ws.jjt = s.jjt;
    ws.err6 = s.err;
    ws.sol6 = s.y;
    res
}

/// The workspace buffers the iteration works in.
struct Scratch {
    /// 6 x n Jacobian at the current (or, after a trial, the trial) iterate (2.7).
    jac: DMatrix<f64>,
    /// Trial iterate `q + dq` (n).
    q_trial: DVector<f64>,
    /// `J J^T + lambda^2 I` and then its Cholesky factor (6 x 6).
    jjt: DMatrix<f64>,
    /// Task error of the current iterate (6; the last 3 are 0 for position targets).
    err: DVector<f64>,
    /// Solution `y` of `(J J^T + lambda^2 I) y = e` (6).
    y: DVector<f64>,
}

/// The target in the form the iteration needs.
struct Goal {
    p_ref: Vector3<f64>,
    /// `None` for position-only targets.
    r_ref: Option<Matrix3<f64>>,
}

impl Goal {
    fn new(target: &IkTarget) -> Result<Self> {
        match target {
            IkTarget::Position(p) => {
                finite("target.position", p.as_slice())?;
                Ok(Self {
                    p_ref: *p,
                    r_ref: None,
                })
            }
            IkTarget::Pose(iso) => {
                finite("target.position", iso.translation.vector.as_slice())?;
                let quat = iso.rotation.quaternion();
                finite("target.rotation", quat.coords.as_slice())?;
                let norm = quat.norm();
                if (norm - 1.0).abs() > 1e-6 {
                    return Err(invalid(
                        "target.rotation",
                        format!("quaternion is not unit (norm {norm})"),
                    ));
                }
                // Renormalise: a quaternion off by rounding gives a slightly scaled matrix.
                let unit = nalgebra::UnitQuaternion::new_normalize(*quat);
                Ok(Self {
                    p_ref: iso.translation.vector,
                    r_ref: Some(unit.to_rotation_matrix().into_inner()),
                })
            }
        }
    }

    fn rows(&self) -> usize {
        if self.r_ref.is_some() { 6 } else { 3 }
    }

    /// Task error `e = [p_ref - p; log(R_ref R^T)]` (Algorithm 1, line 3, in world frame;
    /// the last three entries are 0 for position-only targets).
    fn error(&self, r: &Matrix3<f64>, p: &Vector3<f64>) -> Vector6<f64> {
        let dp = self.p_ref - p;
        let dw = match &self.r_ref {
            Some(r_ref) => log_so3(&(r_ref * r.transpose())),
            None => Vector3::zeros(),
        };
        Vector6::new(dp.x, dp.y, dp.z, dw.x, dw.y, dw.z)
    }
}

fn finite(name: &'static str, v: &[f64]) -> Result<()> {
    crate::error::check_finite(name, v)
}

/// Position and orientation error norms of a task error vector.
#[inline]
fn norms(e: &DVector<f64>) -> (f64, f64) {
    (e.fixed_rows::<3>(0).norm(), e.fixed_rows::<3>(3).norm())
}

/// The rotation vector (axis * angle, angle in [0, pi]) of a rotation matrix: the log map
/// of SO(3). Accurate to rounding for small angles (no `acos` near 1) and near pi.
pub(crate) fn log_so3(r: &Matrix3<f64>) -> Vector3<f64> {
    // v = sin(theta) * axis, c = cos(theta).
    let v = 0.5
        * Vector3::new(
            r[(2, 1)] - r[(1, 2)],
            r[(0, 2)] - r[(2, 0)],
            r[(1, 0)] - r[(0, 1)],
        );
    let s = v.norm();
    let c = (0.5 * (r.trace() - 1.0)).clamp(-1.0, 1.0);
    let theta = s.atan2(c);
    if c > -0.5 {
        // theta < 2 pi / 3: sin(theta) is large enough (or theta/s -> 1) for v.
        if s == 0.0 {
            return Vector3::zeros();
        }
        return v * (theta / s);
    }
    // Near pi the skew part vanishes; use the symmetric part
    // (R + R^T) / 2 - c I = (1 - c) a a^T.
    let b = 0.5 * (r + r.transpose()) - c * Matrix3::identity();
    let k = (0..3)
        .max_by(|&i, &j| b[(i, i)].total_cmp(&b[(j, j)]))
        .unwrap_or(0);
    let denom = (b[(k, k)].max(0.0) * (1.0 - c)).sqrt();
    if denom == 0.0 {
        return Vector3::zeros();
    }
    let mut axis: Vector3<f64> = b.column(k) / denom;
    let an = axis.norm();
    if an > 0.0 {
        axis /= an;
    }
    if axis.dot(&v) < 0.0 {
        axis = -axis;
    }
    axis * theta
}

fn clamp_into_limits(model: &Model, q: &mut [f64]) {
    for (qi, j) in q.iter_mut().zip(model.joints()) {
        if let Some([lo, hi]) = j.limits {
            *qi = qi.clamp(lo, hi);
        }
    }
}

/// Damped least-squares solve `(J J^T + mu I) y = e` on the first `rows` task rows, in
/// the workspace's 6 x 6 buffer (unused rows are identity, so their `y` is 0). `false` if
/// the Cholesky factorisation fails (mu too small for the rounding in `J J^T`).
fn dls_solve(s: &mut Scratch, rows: usize, mu: f64) -> bool {
    let jac = &s.jac;
    let n = jac.ncols();
    s.jjt.fill(0.0);
    s.jjt.fill_diagonal(1.0);
    for r in 0..rows {
        for c in 0..=r {
            let mut acc = 0.0;
            for k in 0..n {
                acc += jac[(r, k)] * jac[(c, k)];
            }
            s.jjt[(r, c)] = acc;
            s.jjt[(c, r)] = acc;
        }
        s.jjt[(r, r)] += mu;
    }
    if cholesky_in_place(&mut s.jjt).is_err() {
        return false;
    }
    s.y.copy_from(&s.err);
    cholesky_solve_in_place(&s.jjt, s.y.as_mut_slice());
    s.y.iter().all(|v| v.is_finite())
}

/// Computes the trial iterate `q_trial = q + dq` with `dq = J^T y` (2.9), damped by `mu`,
/// scaled to `max_step` and (optionally) projected into the joint limits. Joints resting
/// on a limit that the step would push past it are locked by zeroing their Jacobian
/// column, and the step is recomputed. Returns `false` if the linear solve failed.
fn trial_step(
    model: &Model,
    goal: &Goal,
    options: &IkOptions,
    mu: f64,
    q: &[f64],
    s: &mut Scratch,
) -> bool {
    let n = model.dof();
    let rows = goal.rows();
    // Each pass locks at least one more joint or stops: at most n + 1 passes.
    for _ in 0..=n {
        if !dls_solve(s, rows, mu) {
            return false;
        }
        let mut dq_max: f64 = 0.0;
        for i in 0..n {
            let mut d = 0.0;
            for r in 0..rows {
                d += s.jac[(r, i)] * s.y[r];
            }
            s.q_trial[i] = d;
            dq_max = dq_max.max(d.abs());
        }
        let mut locked = false;
        if options.respect_limits {
            for (i, j) in model.joints().iter().enumerate() {
                if let Some([lo, hi]) = j.limits {
                    let d = s.q_trial[i];
                    if ((q[i] <= lo && d < 0.0) || (q[i] >= hi && d > 0.0))
                        && s.jac.column(i).iter().any(|&v| v != 0.0)
                    {
                        s.jac.column_mut(i).fill(0.0);
                        locked = true;
                    }
                }
            }
        }
        if locked {
            continue;
        }
        let scale = if dq_max > options.max_step {
            options.max_step / dq_max
        } else {
            1.0
        };
        for (qt, &qi) in s.q_trial.iter_mut().zip(q) {
            *qt = qi + scale * *qt;
        }
        if options.respect_limits {
            clamp_into_limits(model, s.q_trial.as_mut_slice());
        }
        return true;
    }
    // Every joint is locked: no motion is possible within the limits.
    s.q_trial.as_mut_slice().copy_from_slice(q);
    true
}

fn solve(
    model: &Model,
    ws: &mut Workspace,
    goal: &Goal,
    options: &IkOptions,
    q: &mut [f64],
    s: &mut Scratch,
) -> Result<IkSolution> {
    let lambda = options.damping;
    let (mu_min, mu_max) = ((1e-6 * lambda).powi(2), (1e6 * lambda).powi(2));
    let mut mu = lambda * lambda;

    let not_converged = |iterations: usize, e: &DVector<f64>| {
        let (position_error, orientation_error) = norms(e);
        DynamicsError::IkNotConverged {
            iterations,
            position_error,
            orientation_error,
        }
    };

    // Algorithm 1, lines 2-3.
    let (r, p) = forward_kinematics_and_jacobian(model, ws, q, &mut s.jac)?;
    s.err.copy_from(&goal.error(&r, &p));
    let mut cost = s.err.norm_squared();
    let mut iterations = 0;
    // Line 4: threshold test.
    loop {
        let (ep, eo) = norms(&s.err);
        if ep <= options.position_tolerance && eo <= options.orientation_tolerance {
            return Ok(IkSolution {
                iterations,
                position_error: ep,
                orientation_error: eo,
            });
        }
        if iterations == options.max_iterations {
            return Err(not_converged(iterations, &s.err));
        }
        iterations += 1;
        // Line 7, damped: dq = J^T (J J^T + mu I)^-1 e.
        if !trial_step(model, goal, options, mu, q, s) {
            // J J^T + mu I not numerically positive definite: damp more (and restore the
            // Jacobian columns that joint-limit locking may have zeroed).
            if mu >= mu_max {
                return Err(not_converged(iterations, &s.err));
            }
            mu = (mu * 10.0).min(mu_max);
            forward_kinematics_and_jacobian(model, ws, q, &mut s.jac)?;
            continue;
        }
        // Line 2 at the trial point (also gives the Jacobian for the next step).
        let (r, p) = forward_kinematics_and_jacobian(model, ws, s.q_trial.as_slice(), &mut s.jac)?;
        let e_trial = goal.error(&r, &p);
        let cost_trial = e_trial.norm_squared();
        if cost_trial < cost {
            // Line 8: accept, and trust the linear model more.
            q.copy_from_slice(s.q_trial.as_slice());
            s.err.copy_from(&e_trial);
            cost = cost_trial;
            mu = (mu * 0.1).max(mu_min);
        } else {
            // Reject: restore J at q, damp more. At the largest damping the step is a
            // tiny gradient step; if that cannot lower the error, q is a local minimum.
            if mu >= mu_max {
                return Err(not_converged(iterations, &s.err));
            }
            mu = (mu * 10.0).min(mu_max);
            forward_kinematics_and_jacobian(model, ws, q, &mut s.jac)?;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Rotation3;

    fn check_log(axis: Vector3<f64>, angle: f64) {
        let w = axis.normalize() * angle;
        let r = Rotation3::new(w).into_inner();
        let got = log_so3(&r);
        assert!(
            (got - w).norm() <= 1e-12 * (1.0 + angle),
            "axis {axis:?} angle {angle}: got {got:?}"
        );
    }

    #[test]
    fn log_map_is_accurate_from_tiny_angles_to_pi() {
        let axes = [
            Vector3::new(1.0, 0.0, 0.0),
            Vector3::new(0.0, -1.0, 0.0),
            Vector3::new(0.3, -0.5, 0.8),
            Vector3::new(-0.9, 0.1, 0.2),
        ];
        for axis in axes {
            let pi = std::f64::consts::PI;
            for angle in [
                0.0,
                1e-14,
                1e-9,
                1e-4,
                0.5,
                2.0,
                2.2,
                3.0,
                pi - 1e-3,
                pi - 1e-7,
            ] {
                check_log(axis, angle);
            }
        }
        // Exactly pi: the axis up to sign.
        let r = Rotation3::new(Vector3::new(0.0, 0.6, 0.8) * std::f64::consts::PI).into_inner();
        let got = log_so3(&r);
        assert!((got.norm() - std::f64::consts::PI).abs() < 1e-12);
        assert!((got.normalize().dot(&Vector3::new(0.0, 0.6, 0.8)).abs() - 1.0).abs() < 1e-12);
    }
}
