//! Standard Denavit-Hartenberg tables (thesis Table 2.1, eqs. 2.1-2.5).
//!
//! Link `i` of a standard-DH table is the homogeneous transform (2.1)-(2.3)
//! `A_i = Rz(theta_i) Tz(d_i) Tx(a_i) Rx(alpha_i)` with `theta_i = q_i + offset_i` for a
//! revolute joint (and `d_i = q_i + d_i` for a prismatic one); joint `i` moves about
//! `z_{i-1}`. Inertial parameters of link `i` are given in frame `{i}` (after `A_i`), as in
//! the Robotics Toolbox.
//!
//! Conversion to the chain representation of [`crate::model`]: body frame `i` is frame
//! `{i-1}` moved by the joint, `B_i = {i-1} Rz(q_i)` (or `Tz(q_i)`), so the fixed part
//! `F_i = Rz(offset_i) Tz(d_i) Tx(a_i) Rx(alpha_i)` becomes the placement of the next body
//! and the link frame of this one, and the inertial parameters are moved from `{i}` to
//! `B_i` by `F_i`.

use std::collections::BTreeMap;

use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use serde::{Deserialize, Serialize};

use crate::drive::{DcMotor, Drive};
use crate::error::{Num, Result, invalid};
use crate::inertial::Inertial;
use crate::limits::MAX_LENGTH;
use crate::model::{JointKind, JointSpec, Model, ModelSpec, check_dof};

/// One row of a standard-DH table with the link's dynamics.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DhLink {
    /// Joint name.
    pub name: String,
    /// Revolute or prismatic.
    pub kind: JointKind,
    /// Link length `a_i`, m.
    pub a: f64,
    /// Link twist `alpha_i`, rad.
    pub alpha: f64,
    /// Link offset `d_i`, m (for a prismatic joint, added to `q_i`).
    pub d: f64,
    /// Joint offset: `theta_i = q_i + offset` (revolute); the constant `theta_i` (prismatic).
    pub offset: f64,
    /// Inertial parameters in frame `{i}` (after `A_i`).
    pub inertial: Inertial,
    /// Position limits.
    pub limits: Option<[f64; 2]>,
    /// Velocity limit.
    pub velocity_limit: Option<f64>,
    /// Gearbox, armature and friction.
    pub drive: Drive,
    /// DC-motor constants.
    pub motor: Option<DcMotor>,
}

/// The fixed part `F_i = Rz(offset) Tz(d) Tx(a) Rx(alpha)` of a DH row.
pub fn dh_fixed(a: f64, alpha: f64, d: f64, offset: f64) -> Isometry3<f64> {
    let rz = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), offset);
    let rx = UnitQuaternion::from_axis_angle(&Vector3::x_axis(), alpha);
    // Rz(theta) Tz(d) Tx(a) Rx(alpha): translation Rz(theta) [a, 0, d], rotation Rz Rx.
    let (s, c) = offset.sin_cos();
    Isometry3::from_parts(Translation3::new(a * c, a * s, d), rz * rx)
}

/// The homogeneous transform (2.1) of a DH row at joint value `q`.
pub fn dh_transform(link: &DhLink, q: f64) -> Isometry3<f64> {
    match link.kind {
        JointKind::Revolute => dh_fixed(link.a, link.alpha, link.d, link.offset + q),
        JointKind::Prismatic => dh_fixed(link.a, link.alpha, link.d + q, link.offset),
    }
}

/// A robot described by a standard-DH table.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DhRobot {
    /// Robot name.
    pub name: String,
    /// Gravity in the world frame.
    pub gravity: Vector3<f64>,
    /// Base pose in the world.
    pub base: Isometry3<f64>,
    /// Tool pose in the last DH frame `{n}`.
    pub tool: Isometry3<f64>,
    /// The rows, base to tip.
    pub links: Vec<DhLink>,
    /// Named configurations.
    pub poses: BTreeMap<String, Vec<f64>>,
}

impl DhRobot {
    /// Converts the table to the chain representation and validates it: at most
    /// [`crate::limits::MAX_DOF`] rows (checked first), `a` and `d` finite with magnitude
    /// at most [`MAX_LENGTH`], angles finite, each link's body physical
    /// ([`Inertial::validate`], named `joint[i] (name).inertial`), then everything
    /// [`Model::from_spec`] checks.
    pub fn build(&self) -> Result<Model> {
        if self.links.is_empty() {
            return Err(invalid("links", "a DH table needs at least one row"));
        }
        check_dof("links", self.links.len())?;
        let mut joints = Vec::with_capacity(self.links.len());
        let mut placement = Isometry3::identity();
        for (i, l) in self.links.iter().enumerate() {
            for (name, v, max) in [
                ("a", l.a, MAX_LENGTH),
                ("alpha", l.alpha, f64::INFINITY),
                ("d", l.d, MAX_LENGTH),
                ("offset", l.offset, f64::INFINITY),
            ] {
                if !(v.is_finite() && v.abs() <= max) {
                    let allowed = if max.is_finite() {
                        format!("finite with magnitude <= {max:e} m (MAX_LENGTH)")
                    } else {
                        "finite".to_string()
                    };
                    return Err(invalid(
                        format!("links[{i}] ({}).{name}", l.name),
                        format!("must be {allowed}, got {}", Num(v)),
                    ));
                }
            }
            // The body as written (frame {i}), so that an error reports the values of the
            // table; `Model::from_spec` checks it again in the body frame.
            l.inertial
                .validate(&format!("joint[{i}] ({}).inertial", l.name))?;
            let fixed = dh_fixed(l.a, l.alpha, l.d, l.offset);
            joints.push(JointSpec {
                name: l.name.clone(),
                link_name: format!("link{}", i + 1),
                kind: l.kind,
                placement,
                inertial: l.inertial.transformed(&fixed),
                link_frame: fixed,
                limits: l.limits,
                velocity_limit: l.velocity_limit,
                effort_limit: None,
                drive: l.drive,
                motor: l.motor,
            });
            placement = fixed;
        }
        Model::from_spec(ModelSpec {
            name: self.name.clone(),
            gravity: self.gravity,
            base: self.base,
            tool: placement * self.tool,
            joints,
            poses: self.poses.clone(),
            gravity_only: false,
        })
    }
}
