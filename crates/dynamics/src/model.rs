//! The immutable, validated robot model (the "Model" half of the Model/Workspace split).
//!
//! Every robot, whether it comes from a standard-DH table, a URDF file or a robot file,
//! is stored as the same serial chain of `n` one-degree-of-freedom joints:
//!
//! * body `i` has a **body frame** whose z axis is the joint axis. Its pose in the body
//!   frame of body `i-1` (the base frame for `i = 0`) is `placement_i * Joint_i(q_i)`, where
//!   `Joint_i(q) = Rz(q)` for a revolute and `Tz(q)` for a prismatic joint;
//! * the inertial parameters of body `i` are expressed in that body frame;
//! * `link_frame_i` maps the body frame to the frame the user knows (the DH frame `{i}` or
//!   the URDF link frame), so that [`crate::kinematics::link_pose`] reports familiar frames;
//! * the tool (end-effector) frame is fixed to the last body.
//!
//! Aligning every joint with z (Pinocchio's `RZ`/`PZ` joints) makes the recursive
//! algorithms cheap: a joint rotation costs one `sin_cos` and 12 multiplications.

use std::collections::BTreeMap;

use nalgebra::{Isometry3, Matrix3, Vector3};
use serde::{Deserialize, Serialize};

use crate::drive::{DcMotor, Drive};
use crate::error::{DynamicsError, Num, Result, invalid};
use crate::inertial::Inertial;
use crate::limits::{MAX_DOF, MAX_EXTENT, MAX_GRAVITY};

/// The kind of a one-degree-of-freedom joint.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum JointKind {
    /// Rotation about the body z axis, `q` in rad.
    Revolute,
    /// Translation along the body z axis, `q` in m.
    Prismatic,
}

/// One joint and the body it moves, in the chain representation described in the module
/// documentation. This is also the serialised form of a [`Model`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct JointSpec {
    /// Joint name (unique in the model).
    pub name: String,
    /// Name of the link (body) this joint moves.
    pub link_name: String,
    /// Revolute or prismatic.
    pub kind: JointKind,
    /// Pose of the body frame at `q = 0` in the previous body frame (base frame for the
    /// first joint). The joint axis is the z axis of this frame.
    pub placement: Isometry3<f64>,
    /// Inertial parameters of the moved body, in its body frame.
    pub inertial: Inertial,
    /// Body frame to the user's link frame (DH frame `{i}`, URDF link frame).
    pub link_frame: Isometry3<f64>,
    /// Position limits `[lower, upper]` (rad or m), if any.
    pub limits: Option<[f64; 2]>,
    /// Velocity limit (rad/s or m/s), if any.
    pub velocity_limit: Option<f64>,
    /// Effort limit (N m or N), if any.
    pub effort_limit: Option<f64>,
    /// Gearbox, armature and friction.
    pub drive: Drive,
    /// DC-motor constants, if the joint is voltage driven.
    pub motor: Option<DcMotor>,
}

impl JointSpec {
    /// A revolute joint with the given placement and body, no limits, an ideal drive.
    pub fn revolute(name: &str, placement: Isometry3<f64>, inertial: Inertial) -> Self {
        Self {
            name: name.to_string(),
            link_name: format!("{name}_link"),
            kind: JointKind::Revolute,
            placement,
            inertial,
            link_frame: Isometry3::identity(),
            limits: None,
            velocity_limit: None,
            effort_limit: None,
            drive: Drive::default(),
            motor: None,
        }
    }
}

/// Serialised form of a [`Model`]: the general chain representation. Robot files in
/// the DH format are converted to this by [`crate::robot_file`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ModelSpec {
    /// Robot name.
    pub name: String,
    /// Gravitational acceleration in the world frame, m/s^2 (e.g. `[0, 0, -9.81]`).
    pub gravity: Vector3<f64>,
    /// Pose of the robot's base frame in the world.
    pub base: Isometry3<f64>,
    /// Pose of the tool (end-effector) frame in the last body frame.
    pub tool: Isometry3<f64>,
    /// The joints, base to tip.
    pub joints: Vec<JointSpec>,
    /// Named configurations (e.g. `qz`, `qr`).
    #[serde(default)]
    pub poses: BTreeMap<String, Vec<f64>>,
    /// True when the model was edited to keep gravity only (see [`Model::gravity_only`]).
    #[serde(default)]
    pub gravity_only: bool,
}

/// Per-joint quantities precomputed from the spec for the recursive algorithms.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Cached {
    pub kind: JointKind,
    /// Rotation part of the placement.
    pub rot: Matrix3<f64>,
    /// Translation part of the placement.
    pub pos: Vector3<f64>,
    /// Mass.
    pub mass: f64,
    /// First moment `m c` in the body frame.
    pub h: Vector3<f64>,
    /// Inertia about the body-frame origin.
    pub io: Matrix3<f64>,
    /// Joint-side armature `G^2 J_m`.
    pub armature: f64,
}

/// A validated serial-chain robot model. Immutable: edits return a new model.
///
/// Build one with [`Model::from_spec`], [`crate::dh::DhRobot::build`],
/// [`crate::urdf::from_urdf_file`] or [`crate::robot_file::load`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "ModelSpec", into = "ModelSpec")]
pub struct Model {
    spec: ModelSpec,
    pub(crate) cached: Vec<Cached>,
    /// Gravity in the base frame.
    pub(crate) gravity_base: Vector3<f64>,
}

impl TryFrom<ModelSpec> for Model {
    type Error = DynamicsError;
    fn try_from(spec: ModelSpec) -> Result<Self> {
        Model::from_spec(spec)
    }
}

impl From<Model> for ModelSpec {
    fn from(m: Model) -> Self {
        m.spec
    }
}

/// Checks a pose of the chain form: finite, a unit rotation quaternion (within 1e-6) and
/// translation coordinates of magnitude at most [`MAX_EXTENT`].
pub(crate) fn check_isometry(field: &str, iso: &Isometry3<f64>) -> Result<()> {
    let t = iso.translation.vector;
    let q = iso.rotation.quaternion().coords;
    if let Some(v) = t.iter().chain(q.iter()).find(|v| !v.is_finite()) {
        return Err(invalid(field, format!("pose must be finite, got {v}")));
    }
    let norm = q.norm();
    if (norm - 1.0).abs() > 1e-6 {
        return Err(invalid(
            format!("{field}.rotation"),
            format!("must be a unit quaternion (norm 1 within 1e-6), got norm {norm}"),
        ));
    }
    if let Some((axis, v)) = t.iter().enumerate().find(|(_, v)| v.abs() > MAX_EXTENT) {
        return Err(invalid(
            format!("{field}.translation[{axis}]"),
            format!(
                "must have magnitude <= {MAX_EXTENT:e} m (MAX_EXTENT), got {}",
                Num(*v)
            ),
        ));
    }
    Ok(())
}

/// Checks a model's gravity vector: finite components of magnitude at most
/// [`MAX_GRAVITY`].
pub(crate) fn check_gravity(field: &str, g: &Vector3<f64>) -> Result<()> {
    if let Some((axis, v)) = g
        .iter()
        .enumerate()
        .find(|(_, v)| !(v.is_finite() && v.abs() <= MAX_GRAVITY))
    {
        return Err(invalid(
            format!("{field}[{axis}]"),
            format!(
                "must be finite with magnitude <= {MAX_GRAVITY:e} m/s^2 (MAX_GRAVITY), got {}",
                Num(*v)
            ),
        ));
    }
    Ok(())
}

/// Checks a number of joints against [`MAX_DOF`] (before anything per joint is
/// allocated).
pub(crate) fn check_dof(field: &str, n: usize) -> Result<()> {
    if n == 0 {
        return Err(invalid(field, "a model needs at least one joint"));
    }
    if n > MAX_DOF {
        return Err(invalid(
            field,
            format!("has {n} joints; at most {MAX_DOF} (MAX_DOF) are allowed"),
        ));
    }
    Ok(())
}

impl Model {
    /// Validates a spec and builds the model.
    ///
    /// The model must be physical (every rule and bound of [`crate::limits`]): at most
    /// [`MAX_DOF`] joints, checked before anything is allocated; each joint's body
    /// ([`Inertial::validate`]: mass, centre of mass, inertia with the triangle
    /// inequality; positions of the chain form are bounded by [`MAX_EXTENT`]), drive
    /// ([`Drive::validate`]) and motor ([`DcMotor::validate`]); finite, bounded poses with
    /// unit rotations; bounded gravity; ordered finite limits; named poses of the right
    /// length. Errors name the offending field, e.g.
    /// `joint[2] (elbow).inertial.mass`, its value and what is allowed.
    pub fn from_spec(spec: ModelSpec) -> Result<Self> {
        check_dof("joints", spec.joints.len())?;
        check_gravity("gravity", &spec.gravity)?;
        check_isometry("base", &spec.base)?;
        check_isometry("tool", &spec.tool)?;
        let n = spec.joints.len();
        let mut cached = Vec::with_capacity(n);
        for (i, j) in spec.joints.iter().enumerate() {
            let field = format!("joint[{i}] ({})", j.name);
            if spec.joints[..i].iter().any(|o| o.name == j.name) {
                return Err(invalid(&field, "duplicate joint name"));
            }
            check_isometry(&format!("{field}.placement"), &j.placement)?;
            check_isometry(&format!("{field}.link_frame"), &j.link_frame)?;
            j.inertial.validate_in_chain(&format!("{field}.inertial"))?;
            j.drive.validate(&format!("{field}.drive"))?;
            if let Some(m) = &j.motor {
                m.validate(&format!("{field}.motor"))?;
            }
            if let Some([lo, hi]) = j.limits
                && (!lo.is_finite() || !hi.is_finite() || lo > hi)
            {
                return Err(invalid(
                    format!("{field}.limits"),
                    format!("need finite lower <= upper, got [{}, {}]", Num(lo), Num(hi)),
                ));
            }
            for (name, v) in [
                ("velocity_limit", j.velocity_limit),
                ("effort_limit", j.effort_limit),
            ] {
                if let Some(v) = v
                    && !(v.is_finite() && v > 0.0)
                {
                    return Err(invalid(
                        format!("{field}.{name}"),
                        format!("must be finite and > 0, got {}", Num(v)),
                    ));
                }
            }
            cached.push(Cached::of(j));
        }
        for (name, q) in &spec.poses {
            if q.len() != n {
                return Err(invalid(
                    format!("poses.{name}"),
                    format!("has {} values, the model has {n} joints", q.len()),
                ));
            }
            if let Some(i) = q.iter().position(|v| !v.is_finite()) {
                return Err(invalid(
                    format!("poses.{name}[{i}]"),
                    format!("must be finite, got {}", q[i]),
                ));
            }
        }
        let gravity_base = spec.base.rotation.inverse_transform_vector(&spec.gravity);
        Ok(Self {
            spec,
            cached,
            gravity_base,
        })
    }

    /// Builds the model of a spec that is known to be valid (an edit of a valid model that
    /// only zeroes friction or armature, or sets the gravity-only flag) without checking
    /// it again; used where re-validation cannot fail, so that no edit ever panics.
    pub(crate) fn from_valid_spec(spec: ModelSpec) -> Self {
        let cached = spec.joints.iter().map(Cached::of).collect();
        let gravity_base = spec.base.rotation.inverse_transform_vector(&spec.gravity);
        Self {
            spec,
            cached,
            gravity_base,
        }
    }

    /// The serialisable description of this model.
    pub fn spec(&self) -> &ModelSpec {
        &self.spec
    }

    /// Consumes the model and returns its spec (to edit it and build a new model).
    pub fn into_spec(self) -> ModelSpec {
        self.spec
    }

    /// Robot name.
    pub fn name(&self) -> &str {
        &self.spec.name
    }

    /// Number of joints (degrees of freedom).
    #[inline]
    pub fn dof(&self) -> usize {
        self.cached.len()
    }

    /// The joints, base to tip.
    pub fn joints(&self) -> &[JointSpec] {
        &self.spec.joints
    }

    /// Gravitational acceleration in the world frame.
    pub fn gravity(&self) -> Vector3<f64> {
        self.spec.gravity
    }

    /// Base pose in the world.
    pub fn base(&self) -> &Isometry3<f64> {
        &self.spec.base
    }

    /// Tool pose in the last body frame.
    pub fn tool(&self) -> &Isometry3<f64> {
        &self.spec.tool
    }

    /// Named configurations shipped with the model.
    pub fn poses(&self) -> &BTreeMap<String, Vec<f64>> {
        &self.spec.poses
    }

    /// A named configuration, if the model has it.
    pub fn pose(&self, name: &str) -> Option<&[f64]> {
        self.spec.poses.get(name).map(|v| v.as_slice())
    }

    /// True when the model was edited by [`Model::gravity_only`]: its
    /// [`crate::inverse_dynamics`] then returns `G(q)` alone.
    pub fn is_gravity_only(&self) -> bool {
        self.spec.gravity_only
    }

    /// True when every joint has DC-motor constants (voltage control possible).
    pub fn has_motors(&self) -> bool {
        self.spec.joints.iter().all(|j| j.motor.is_some())
    }

    /// Position limits per joint, `None` where unlimited.
    pub fn limits(&self) -> impl Iterator<Item = Option<[f64; 2]>> + '_ {
        self.spec.joints.iter().map(|j| j.limits)
    }

    /// Index of a joint by name.
    pub fn joint_index(&self, name: &str) -> Option<usize> {
        self.spec.joints.iter().position(|j| j.name == name)
    }

    /// Returns an error unless `q` is within the joint limits (inclusive).
    pub fn check_limits(&self, q: &[f64]) -> Result<()> {
        crate::error::check_vec("q", q, self.dof())?;
        for (i, (j, &v)) in self.spec.joints.iter().zip(q).enumerate() {
            if let Some([lo, hi]) = j.limits
                && (v < lo || v > hi)
            {
                return Err(invalid(
                    format!("q[{i}] ({})", j.name),
                    format!("{v} is outside the joint limits [{lo}, {hi}]"),
                ));
            }
        }
        Ok(())
    }
}

impl Cached {
    fn of(j: &JointSpec) -> Self {
        Cached {
            kind: j.kind,
            rot: *j.placement.rotation.to_rotation_matrix().matrix(),
            pos: j.placement.translation.vector,
            mass: j.inertial.mass,
            h: j.inertial.first_moment(),
            io: j.inertial.inertia_about_origin(),
            armature: j.drive.armature(),
        }
    }

    /// Rotation and origin of the body frame in the previous body frame at joint value `q`:
    /// `placement * Rz(q)` (revolute) or `placement * Tz(q)` (prismatic).
    #[inline(always)]
    pub(crate) fn transform(&self, q: f64) -> (Matrix3<f64>, Vector3<f64>) {
        match self.kind {
            JointKind::Revolute => {
                let (s, c) = q.sin_cos();
                let r0 = self.rot.column(0);
                let r1 = self.rot.column(1);
                let r2 = self.rot.column(2);
                let c0 = r0 * c + r1 * s;
                let c1 = r1 * c - r0 * s;
                (Matrix3::from_columns(&[c0, c1, r2.into()]), self.pos)
            }
            JointKind::Prismatic => (self.rot, self.pos + self.rot.column(2) * q),
        }
    }
}

impl Model {
    /// Replaces the inertial parameters and drive of joint `i` in place and refreshes the
    /// cached quantities (no allocation). The caller has validated both.
    pub(crate) fn set_joint_dynamics_unchecked(
        &mut self,
        i: usize,
        inertial: Inertial,
        drive: Drive,
    ) {
        let j = &mut self.spec.joints[i];
        j.inertial = inertial;
        j.drive = drive;
        let c = &mut self.cached[i];
        c.mass = inertial.mass;
        c.h = inertial.first_moment();
        c.io = inertial.inertia_about_origin();
        c.armature = drive.armature();
    }
}
