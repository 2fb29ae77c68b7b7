//! Desired joint trajectories sampled at the control period: `q_d`, `qd_d`, `qdd_d`.
//!
//! Joint-space trajectories (persistently exciting sinusoids (4.2), motor babbling) are
//! evaluated analytically; task-space paths (figure-8 (4.1)/(6.1), asterisk of 5.3.1) are
//! converted to joint space by inverse kinematics sample by sample, each seeded from the
//! previous one, with velocity and acceleration by numerical differentiation as in the
//! thesis (or from the analytic task-space derivatives through the Jacobian). Everything
//! is deterministic; random parts take a seed.

mod asterisk;
mod babbling;
mod figure8;
pub mod pe;
mod task;

pub use asterisk::Asterisk;
pub use babbling::Babbling;
pub use figure8::{Figure8, Figure8Shape, WristOscillation};
pub use pe::{PeForm, PersistentExcitation};
pub use task::{Derivatives, IkConversion, TaskPath, to_joint_space};

use invdyn_dynamics::Model;
use serde::{Deserialize, Serialize};

use crate::error::{Num, Result, SimError, check_dt, invalid};
use crate::limits::MAX_TRAJECTORY_VALUES;

/// Number of samples `round(duration / dt) + extra` of a `dof`-joint table, checked
/// (finite, and at most [`MAX_TRAJECTORY_VALUES`] values in all) before anything is
/// allocated; `field` names the duration in the error.
pub(crate) fn sample_count(
    field: &str,
    duration: f64,
    dt: f64,
    dof: usize,
    extra: usize,
) -> Result<usize> {
    let ratio = (duration / dt).round();
    let max_samples = MAX_TRAJECTORY_VALUES / dof.max(1);
    if !(ratio.is_finite() && ratio >= 0.0) || ratio + extra as f64 > max_samples as f64 {
        return Err(invalid(
            field,
            format!(
                "{} s at dt = {} s gives {} samples of {dof} joints; a table may hold at \
                 most {max_samples} ({MAX_TRAJECTORY_VALUES} values, MAX_TRAJECTORY_VALUES)",
                Num(duration),
                Num(dt),
                Num(ratio + extra as f64)
            ),
        ));
    }
    Ok(ratio as usize + extra)
}

/// Checks that `len` samples of `dof` joints fit [`MAX_TRAJECTORY_VALUES`].
fn check_values(field: &str, len: usize, dof: usize) -> Result<usize> {
    match len.checked_mul(dof) {
        Some(v) if v <= MAX_TRAJECTORY_VALUES => Ok(v),
        _ => Err(invalid(
            field,
            format!(
                "{len} samples of {dof} joints exceed {MAX_TRAJECTORY_VALUES} values \
                 (MAX_TRAJECTORY_VALUES)"
            ),
        )),
    }
}

/// The serialised fields of a [`JointTrajectory`], validated on load.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct TableData {
    dof: usize,
    dt: f64,
    periodic: bool,
    q: Vec<f64>,
    qd: Vec<f64>,
    qdd: Vec<f64>,
}

impl TryFrom<TableData> for JointTrajectory {
    type Error = SimError;
    fn try_from(d: TableData) -> Result<Self> {
        JointTrajectory::from_samples(d.dof, d.dt, d.periodic, d.q, d.qd, d.qdd)
    }
}

/// A joint trajectory stored as a table at a fixed period.
///
/// A table holds at least one sample, at most [`MAX_TRAJECTORY_VALUES`] values (samples
/// times joints) per quantity, only finite values, and its period is in
/// `[MIN_DT, MAX_DT]` ([`crate::limits`]); a deserialised table is checked the same way.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "TableData")]
pub struct JointTrajectory {
    dof: usize,
    dt: f64,
    /// Whether sampling past the end wraps around (one period of a periodic motion).
    periodic: bool,
    q: Vec<f64>,
    qd: Vec<f64>,
    qdd: Vec<f64>,
}

impl JointTrajectory {
    /// Builds a table from row-major samples (`len * dof` values each).
    pub fn from_samples(
        dof: usize,
        dt: f64,
        periodic: bool,
        q: Vec<f64>,
        qd: Vec<f64>,
        qdd: Vec<f64>,
    ) -> Result<Self> {
        check_dt("dt", dt)?;
        if q.len() > MAX_TRAJECTORY_VALUES {
            return Err(invalid(
                "samples",
                format!(
                    "{} values exceed {MAX_TRAJECTORY_VALUES} (MAX_TRAJECTORY_VALUES)",
                    q.len()
                ),
            ));
        }
        if dof == 0
            || q.is_empty()
            || !q.len().is_multiple_of(dof)
            || qd.len() != q.len()
            || qdd.len() != q.len()
        {
            return Err(invalid(
                "samples",
                format!(
                    "q, qd, qdd must hold the same whole number of {dof}-joint samples (got {}, {}, {})",
                    q.len(),
                    qd.len(),
                    qdd.len()
                ),
            ));
        }
        if let Some(i) = q.iter().chain(&qd).chain(&qdd).position(|v| !v.is_finite()) {
            return Err(invalid("samples", format!("value {i} is not finite")));
        }
        Ok(Self {
            dof,
            dt,
            periodic,
            q,
            qd,
            qdd,
        })
    }

    /// Samples `f(t, q, qd, qdd)` at `t = k dt`, `k = 0..len`. `len * dof` is checked
    /// against [`MAX_TRAJECTORY_VALUES`] before anything is allocated.
    pub fn tabulate(
        dof: usize,
        dt: f64,
        len: usize,
        periodic: bool,
        mut f: impl FnMut(f64, &mut [f64], &mut [f64], &mut [f64]),
    ) -> Result<Self> {
        check_dt("dt", dt)?;
        if len == 0 {
            return Err(invalid("duration", "gives no samples"));
        }
        let values = check_values("duration", len, dof)?;
        let mut q = vec![0.0; values];
        let mut qd = vec![0.0; values];
        let mut qdd = vec![0.0; values];
        for k in 0..len {
            let r = k * dof..(k + 1) * dof;
            f(
                k as f64 * dt,
                &mut q[r.clone()],
                &mut qd[r.clone()],
                &mut qdd[r],
            );
        }
        Self::from_samples(dof, dt, periodic, q, qd, qdd)
    }

    /// Number of joints.
    pub fn dof(&self) -> usize {
        self.dof
    }

    /// Sampling period, s.
    pub fn dt(&self) -> f64 {
        self.dt
    }

    /// Number of samples.
    pub fn len(&self) -> usize {
        self.q.len() / self.dof
    }

    /// Never true (a table has at least one sample); for clippy's `len` convention.
    pub fn is_empty(&self) -> bool {
        self.q.is_empty()
    }

    /// Duration covered by the table, `len * dt`.
    pub fn duration(&self) -> f64 {
        self.len() as f64 * self.dt
    }

    /// True when sampling wraps around.
    pub fn is_periodic(&self) -> bool {
        self.periodic
    }

    fn index(&self, k: usize) -> usize {
        let len = self.len();
        if self.periodic {
            k % len
        } else {
            k.min(len - 1)
        }
    }

    /// Sample `k` (tick `k` of the control loop): `(q_d, qd_d, qdd_d)`. Past the end a
    /// periodic table wraps around and a finite one repeats its last sample as stored
    /// (the builders of finite tables end them at rest).
    pub fn sample(&self, k: usize) -> (&[f64], &[f64], &[f64]) {
        let i = self.index(k) * self.dof;
        let r = i..i + self.dof;
        (&self.q[r.clone()], &self.qd[r.clone()], &self.qdd[r])
    }

    /// Returns an error naming the first sample outside the model's joint limits.
    pub fn check_limits(&self, model: &Model) -> Result<()> {
        if model.dof() != self.dof {
            return Err(invalid(
                "trajectory",
                format!("has {} joints, the model {}", self.dof, model.dof()),
            ));
        }
        for k in 0..self.len() {
            let (q, _, _) = self.sample(k);
            for (joint, (lim, &value)) in model.limits().zip(q).enumerate() {
                if let Some([lower, upper]) = lim
                    && (value < lower || value > upper)
                {
                    return Err(SimError::OutsideLimits {
                        index: k,
                        t: k as f64 * self.dt,
                        joint,
                        value,
                        lower,
                        upper,
                    });
                }
            }
        }
        Ok(())
    }

    /// The samples of one joint quantity over the whole table (for tests and plots).
    pub fn column(&self, which: Quantity, joint: usize) -> Vec<f64> {
        let data = match which {
            Quantity::Position => &self.q,
            Quantity::Velocity => &self.qd,
            Quantity::Acceleration => &self.qdd,
        };
        data.iter().skip(joint).step_by(self.dof).copied().collect()
    }

    /// Concatenates `other` after `self` (same dof and period); the result is not periodic
    /// and must fit [`MAX_TRAJECTORY_VALUES`].
    pub fn then(mut self, other: &JointTrajectory) -> Result<Self> {
        if other.dof != self.dof || (other.dt - self.dt).abs() > 1e-15 {
            return Err(invalid(
                "trajectory",
                "concatenated tables need the same dof and dt",
            ));
        }
        let total = self.q.len().checked_add(other.q.len());
        if total.is_none_or(|t| t > MAX_TRAJECTORY_VALUES) {
            return Err(invalid(
                "trajectory",
                format!(
                    "the concatenation of {} and {} samples exceeds {MAX_TRAJECTORY_VALUES} \
                     values (MAX_TRAJECTORY_VALUES)",
                    self.len(),
                    other.len()
                ),
            ));
        }
        self.q.extend_from_slice(&other.q);
        self.qd.extend_from_slice(&other.qd);
        self.qdd.extend_from_slice(&other.qdd);
        self.periodic = false;
        Ok(self)
    }
}

/// Which signal of a trajectory.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Quantity {
    /// `q`.
    Position,
    /// `qd`.
    Velocity,
    /// `qdd`.
    Acceleration,
}

/// Minimum-jerk blend `s(u) = 10 u^3 - 15 u^4 + 6 u^5` on `u in [0, 1]` and its first two
/// derivatives with respect to `u`.
#[inline]
pub(crate) fn min_jerk(u: f64) -> (f64, f64, f64) {
    let u = u.clamp(0.0, 1.0);
    let u2 = u * u;
    let u3 = u2 * u;
    (
        u3 * (10.0 - 15.0 * u + 6.0 * u2),
        30.0 * u2 * (1.0 - 2.0 * u + u2),
        60.0 * u * (1.0 - 3.0 * u + 2.0 * u2),
    )
}
