//! Task-space paths and their conversion to joint space by inverse kinematics (thesis
//! 4.1: IK at 1 ms, velocity and acceleration by numerical differentiation).

use invdyn_dynamics::ik::{IkOptions, IkTarget, inverse_kinematics};
use invdyn_dynamics::kinematics::forward_kinematics_and_jacobian;
use invdyn_dynamics::{Model, Workspace};
use nalgebra::{DMatrix, DVector, Isometry3, Translation3, UnitQuaternion, Vector3};
use serde::{Deserialize, Serialize};

use super::JointTrajectory;
use super::sample_count;
use crate::error::{Result, SimError, check_dt, invalid, positive};

/// A path of the tool in the world frame, with analytic derivatives.
pub trait TaskPath {
    /// Tool position at time `t`, m.
    fn position(&self, t: f64) -> Vector3<f64>;
    /// Tool linear velocity, m/s.
    fn velocity(&self, t: f64) -> Vector3<f64>;
    /// Tool linear acceleration, m/s^2.
    fn acceleration(&self, t: f64) -> Vector3<f64>;
    /// Tool orientation, if the path prescribes one (full-pose IK); `None`: position only.
    fn orientation(&self, _t: f64) -> Option<UnitQuaternion<f64>> {
        None
    }
    /// Tool angular velocity in the world frame (zero when no orientation is prescribed).
    fn angular_velocity(&self, _t: f64) -> Vector3<f64> {
        Vector3::zeros()
    }
    /// Tool angular acceleration in the world frame.
    fn angular_acceleration(&self, _t: f64) -> Vector3<f64> {
        Vector3::zeros()
    }
    /// Period of the path if it repeats.
    fn period(&self) -> Option<f64>;
}

/// How joint velocities and accelerations of an IK-converted path are obtained.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Derivatives {
    /// Central differences of the IK solutions at the sampling period (the thesis'
    /// numerical differentiation, second-order accurate).
    #[default]
    Numerical,
    /// From the analytic task-space derivatives through the Jacobian:
    /// `qd = J^+ xd`, `qdd = J^+ (xdd - Jdot qd)` (least squares for redundant arms).
    Analytic,
}

/// Settings of [`to_joint_space`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct IkConversion {
    /// Sampling period, s.
    pub dt: f64,
    /// Duration to tabulate, s. `None`: one period of a periodic path.
    pub duration: Option<f64>,
    /// How to differentiate.
    pub derivatives: Derivatives,
    /// Inverse kinematics settings.
    pub ik: IkOptions,
    /// Check the result against the model's joint limits.
    pub check_limits: bool,
}

impl Default for IkConversion {
    fn default() -> Self {
        Self {
            dt: 1e-3,
            duration: None,
            derivatives: Derivatives::Numerical,
            ik: IkOptions {
                position_tolerance: 1e-10,
                orientation_tolerance: 1e-10,
                ..IkOptions::default()
            },
            check_limits: true,
        }
    }
}

fn target(path: &dyn TaskPath, t: f64) -> IkTarget {
    let p = path.position(t);
    match path.orientation(t) {
        Some(r) => IkTarget::Pose(Isometry3::from_parts(Translation3::from(p), r)),
        None => IkTarget::Position(p),
    }
}

/// Converts a task-space path into a joint trajectory sampled every `dt`.
///
/// Each sample is solved by IK seeded from the previous solution (the first from
/// `q_seed`), so the arm stays on one branch; an unreachable point is an error naming
/// its index and time, never a silently wrong sample. With `duration = None` (or equal
/// to the period) a periodic path gives a periodic table whose differences wrap around.
/// `dt` must be in `[MIN_DT, MAX_DT]` and `duration / dt` samples must fit
/// [`crate::limits::MAX_TRAJECTORY_VALUES`], both checked before anything is allocated
/// (a path period of 1e9 s is an error, not an allocation failure).
pub fn to_joint_space(
    model: &Model,
    path: &dyn TaskPath,
    q_seed: &[f64],
    conv: &IkConversion,
) -> Result<JointTrajectory> {
    check_dt("dt", conv.dt)?;
    let n = model.dof();
    if q_seed.len() != n {
        return Err(invalid(
            "q_seed",
            format!("has length {}, expected {n}", q_seed.len()),
        ));
    }
    let duration = match (conv.duration, path.period()) {
        (Some(d), _) => {
            positive("duration", d)?;
            d
        }
        (None, Some(p)) => p,
        (None, None) => {
            return Err(invalid(
                "duration",
                "needed for a path that does not repeat",
            ));
        }
    };
    // Two extra rows for the central differences at the ends.
    let len = sample_count("duration", duration, conv.dt, n, 2)? - 2;
    if len < 3 {
        return Err(invalid("duration", "gives fewer than 3 samples"));
    }
    let periodic = path
        .period()
        .is_some_and(|p| (p - len as f64 * conv.dt).abs() < 1e-9 * p.max(1.0));
    let mut ws = Workspace::new(model);
    let solve = |ws: &mut Workspace, k: isize, seed: &[f64], out: &mut [f64]| -> Result<()> {
        let t = k as f64 * conv.dt;
        let tg = target(path, t);
        inverse_kinematics(model, ws, &tg, seed, &conv.ik, out).map_err(|source| {
            let p = path.position(t);
            SimError::Unreachable {
                index: k.max(0) as usize,
                t,
                target: [p.x, p.y, p.z],
                source,
            }
        })?;
        Ok(())
    };
    // Rows: sample -1 (for the first central difference of a finite path), 0..len, len.
    let mut q = vec![0.0; (len + 2) * n];
    let mut prev = q_seed.to_vec();
    for k in 0..len {
        let row = (k + 1) * n;
        solve(&mut ws, k as isize, &prev, &mut q[row..row + n])?;
        prev.copy_from_slice(&q[row..row + n]);
    }
    if periodic {
        q.copy_within(len * n..(len + 1) * n, 0);
        q.copy_within(n..2 * n, (len + 1) * n);
    } else {
        let first = q[n..2 * n].to_vec();
        solve(&mut ws, -1, &first, &mut q[0..n])?;
        solve(
            &mut ws,
            len as isize,
            &prev,
            &mut q[(len + 1) * n..(len + 2) * n],
        )?;
    }
    let mut qd = vec![0.0; len * n];
    let mut qdd = vec![0.0; len * n];
    match conv.derivatives {
        Derivatives::Numerical => {
            let (h, h2) = (2.0 * conv.dt, conv.dt * conv.dt);
            for k in 0..len {
                for i in 0..n {
                    let (a, b, c) = (q[k * n + i], q[(k + 1) * n + i], q[(k + 2) * n + i]);
                    qd[k * n + i] = (c - a) / h;
                    qdd[k * n + i] = (c - 2.0 * b + a) / h2;
                }
            }
        }
        Derivatives::Analytic => {
            for k in 0..len {
                let t = k as f64 * conv.dt;
                let qk = &q[(k + 1) * n..(k + 2) * n];
                analytic_rates(
                    model,
                    &mut ws,
                    path,
                    t,
                    qk,
                    &mut qd[k * n..(k + 1) * n],
                    &mut qdd[k * n..(k + 1) * n],
                )?;
            }
        }
    }
    let traj =
        JointTrajectory::from_samples(n, conv.dt, periodic, q[n..(len + 1) * n].to_vec(), qd, qdd)?;
    if conv.check_limits {
        traj.check_limits(model)?;
    }
    Ok(traj)
}

/// `qd = J^+ xd`, `qdd = J^+ (xdd - Jdot qd)` at one sample (rows of J: position, then
/// angular when the path prescribes an orientation).
fn analytic_rates(
    model: &Model,
    ws: &mut Workspace,
    path: &dyn TaskPath,
    t: f64,
    q: &[f64],
    qd: &mut [f64],
    qdd: &mut [f64],
) -> Result<()> {
    let n = model.dof();
    let rows = if path.orientation(t).is_some() { 6 } else { 3 };
    let mut jac = DMatrix::zeros(6, n);
    let jacobian_rows =
        |ws: &mut Workspace, qv: &[f64], jac: &mut DMatrix<f64>| -> Result<DMatrix<f64>> {
            forward_kinematics_and_jacobian(model, ws, qv, jac)?;
            Ok(jac.rows(0, rows).into_owned())
        };
    let j = jacobian_rows(ws, q, &mut jac)?;
    let mut xd = DVector::zeros(rows);
    let mut xdd = DVector::zeros(rows);
    xd.rows_mut(0, 3).copy_from(&path.velocity(t));
    xdd.rows_mut(0, 3).copy_from(&path.acceleration(t));
    if rows == 6 {
        xd.rows_mut(3, 3).copy_from(&path.angular_velocity(t));
        xdd.rows_mut(3, 3).copy_from(&path.angular_acceleration(t));
    }
    let pinv = j
        .clone()
        .pseudo_inverse(1e-12)
        .map_err(|e| invalid("jacobian", e.to_string()))?;
    let v = &pinv * xd;
    // Jdot qd by a central difference of J along qd.
    let eps = 1e-6;
    let qp: Vec<f64> = q.iter().zip(v.iter()).map(|(a, b)| a + eps * b).collect();
    let qm: Vec<f64> = q.iter().zip(v.iter()).map(|(a, b)| a - eps * b).collect();
    let jp = jacobian_rows(ws, &qp, &mut jac)?;
    let jm = jacobian_rows(ws, &qm, &mut jac)?;
    let jdot_qd = (jp - jm) * &v / (2.0 * eps);
    let a = &pinv * (xdd - jdot_qd);
    qd.copy_from_slice(v.as_slice());
    qdd.copy_from_slice(a.as_slice());
    Ok(())
}
