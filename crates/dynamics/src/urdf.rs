//! Building a [`Model`] from a URDF file (urdf-rs).
//!
//! # What is loaded
//!
//! * The kinematic tree must have exactly one root link (the base, fixed to the world)
//!   and no loops; a link with two parents, a joint naming a missing link, or a loop is an
//!   error naming the culprit.
//! * The model is the serial chain from the root to a **tip link**: the one named by the
//!   caller, or by default the child link of the last moving joint when all moving
//!   joints lie on one root-to-leaf path (otherwise the caller must name a tip and the
//!   error lists the candidate leaves).
//! * `revolute` and `continuous` joints on the chain become revolute joints, `prismatic`
//!   ones prismatic; `fixed` joints are merged. Limits, velocity and effort limits are
//!   kept; `<dynamics damping friction>` become viscous and symmetric Coulomb friction.
//! * Every link attached through fixed joints, including fixed branches (a hand with two
//!   fingers), is merged into its moving parent with the parallel-axis theorem. Moving
//!   joints **off** the chain (another arm, gripper fingers on prismatic joints) are locked
//!   at `q = 0` and their links merged the same way, so the total mass stays right.
//! * Zero-mass links (with or without inertia) are accepted; a massless link's inertia
//!   must still be symmetric, positive semi-definite and bounded. Every link must be
//!   physical by the rules of [`crate::limits`] (mass at most `MAX_LINK_MASS`, inertia
//!   satisfying the triangle inequality when the link has mass, origins within
//!   `MAX_LENGTH`), and so must every merged body; each error names the link or joint.
//! * At most `MAX_URDF_LINKS` links and joints (checked before the tree is built), at most
//!   `MAX_DOF` moving joints on the chain, and a file read from a path at most
//!   `MAX_ROBOT_FILE_BYTES`. NaN limits are refused; `<dynamics>` damping and friction
//!   must be finite and non-negative.
//! * `floating`, `planar` and `spherical` joints on the chain, and `mimic` joints, are
//!   not supported and give an error.
//!
//! Internally each joint axis is rotated onto the body z axis (see [`crate::model`]); the
//! URDF link frames are kept as the models' link frames, so
//! [`crate::kinematics::link_pose`] reports the URDF frames.

use std::collections::HashMap;
use std::path::Path;

use nalgebra::{Isometry3, Matrix3, Rotation3, Translation3, Unit, UnitQuaternion, Vector3};

use crate::drive::Drive;
use crate::error::{DynamicsError, Num, Result};
use crate::inertial::Inertial;
use crate::limits::{MAX_DOF, MAX_JOINT_TORQUE, MAX_JOINT_VISCOUS, MAX_LENGTH, MAX_URDF_LINKS};
use crate::model::{JointKind, JointSpec, Model, ModelSpec};

fn err(msg: impl Into<String>) -> DynamicsError {
    DynamicsError::Urdf(msg.into())
}

fn pose(p: &urdf_rs::Pose) -> Isometry3<f64> {
    let [x, y, z] = p.xyz.0;
    let [r, pi, ya] = p.rpy.0;
    Isometry3::from_parts(
        Translation3::new(x, y, z),
        UnitQuaternion::from_euler_angles(r, pi, ya),
    )
}

fn finite_pose(what: &str, p: &urdf_rs::Pose) -> Result<Isometry3<f64>> {
    if let Some(v) = p
        .xyz
        .0
        .iter()
        .chain(p.rpy.0.iter())
        .find(|v| !v.is_finite())
    {
        return Err(err(format!("{what}: origin must be finite, got {v}")));
    }
    if let Some((axis, v)) = p
        .xyz
        .0
        .iter()
        .enumerate()
        .find(|(_, v)| v.abs() > MAX_LENGTH)
    {
        return Err(err(format!(
            "{what}: origin xyz[{axis}] = {} m exceeds MAX_LENGTH = {MAX_LENGTH:e} m",
            Num(*v)
        )));
    }
    Ok(pose(p))
}

/// The inertial of a URDF link in its link frame.
fn link_inertial(link: &urdf_rs::Link) -> Result<Inertial> {
    let ine = &link.inertial;
    let i = &ine.inertia;
    let body = Inertial {
        mass: ine.mass.value,
        com: Vector3::zeros(),
        inertia: Matrix3::new(
            i.ixx, i.ixy, i.ixz, i.ixy, i.iyy, i.iyz, i.ixz, i.iyz, i.izz,
        ),
    };
    body.validate(&format!("link `{}`.inertial", link.name))?;
    let origin = finite_pose(&format!("link `{}` inertial", link.name), &ine.origin)?;
    Ok(body.transformed(&origin))
}

/// A rotation taking the z axis onto `axis`.
fn align_z_to(axis: &Unit<Vector3<f64>>) -> Rotation3<f64> {
    Rotation3::rotation_between(&Vector3::z(), axis).unwrap_or_else(|| {
        // axis == -z: half turn about x.
        Rotation3::from_axis_angle(&Vector3::x_axis(), std::f64::consts::PI)
    })
}

fn is_moving(t: &urdf_rs::JointType) -> bool {
    matches!(
        t,
        urdf_rs::JointType::Revolute
            | urdf_rs::JointType::Continuous
            | urdf_rs::JointType::Prismatic
    )
}

/// Reads a URDF file. `tip` names the end-effector link (see the module docs).
pub fn from_urdf_file(path: &Path, tip: Option<&str>) -> Result<Model> {
    let text = crate::robot_file::read_limited(path)?;
    from_urdf_str(&text, tip)
}

/// Builds a model from URDF text. `tip` names the end-effector link (see the module docs).
pub fn from_urdf_str(text: &str, tip: Option<&str>) -> Result<Model> {
    let robot = urdf_rs::read_from_string(text).map_err(|e| err(format!("cannot parse: {e}")))?;
    build(&robot, tip)
}

struct Tree<'a> {
    robot: &'a urdf_rs::Robot,
    link_index: HashMap<&'a str, usize>,
    /// For each link, the index of the joint whose child it is.
    parent_joint: Vec<Option<usize>>,
    /// For each link, the joints whose parent it is.
    children: Vec<Vec<usize>>,
    root: usize,
}

impl<'a> Tree<'a> {
    fn new(robot: &'a urdf_rs::Robot) -> Result<Self> {
        if robot.links.is_empty() {
            return Err(err("the robot has no links"));
        }
        let mut link_index = HashMap::new();
        for (i, l) in robot.links.iter().enumerate() {
            if link_index.insert(l.name.as_str(), i).is_some() {
                return Err(err(format!("link `{}` is defined twice", l.name)));
            }
        }
        let mut parent_joint = vec![None; robot.links.len()];
        let mut children = vec![Vec::new(); robot.links.len()];
        for (j, joint) in robot.joints.iter().enumerate() {
            let find = |name: &str, role: &str| {
                link_index.get(name).copied().ok_or_else(|| {
                    err(format!(
                        "joint `{}` names a missing {role} link `{name}`",
                        joint.name
                    ))
                })
            };
            let p = find(&joint.parent.link, "parent")?;
            let c = find(&joint.child.link, "child")?;
            if let Some(other) = parent_joint[c] {
                let other: &urdf_rs::Joint = &robot.joints[other];
                return Err(err(format!(
                    "link `{}` has two parent joints (`{}` and `{}`): the joints form a loop, \
                     which a kinematic tree cannot have",
                    joint.child.link, other.name, joint.name
                )));
            }
            parent_joint[c] = Some(j);
            children[p].push(j);
        }
        let roots: Vec<usize> = (0..robot.links.len())
            .filter(|&i| parent_joint[i].is_none())
            .collect();
        let root = match roots.as_slice() {
            [r] => *r,
            [] => return Err(err("no root link: the joints form a loop")),
            many => {
                let names: Vec<&str> = many.iter().map(|&i| robot.links[i].name.as_str()).collect();
                return Err(err(format!(
                    "several root links ({}): the links do not form one tree",
                    names.join(", ")
                )));
            }
        };
        let tree = Self {
            robot,
            link_index,
            parent_joint,
            children,
            root,
        };
        // Every link must be reachable from the root (otherwise a loop hangs elsewhere).
        let mut seen = vec![false; robot.links.len()];
        let mut stack = vec![root];
        while let Some(l) = stack.pop() {
            seen[l] = true;
            for &j in &tree.children[l] {
                stack.push(tree.child_of(j));
            }
        }
        if let Some(i) = seen.iter().position(|s| !s) {
            return Err(err(format!(
                "link `{}` is not connected to the root `{}`: the joints form a loop",
                robot.links[i].name, robot.links[root].name
            )));
        }
        Ok(tree)
    }

    fn child_of(&self, joint: usize) -> usize {
        self.link_index[self.robot.joints[joint].child.link.as_str()]
    }

    fn parent_of(&self, joint: usize) -> usize {
        self.link_index[self.robot.joints[joint].parent.link.as_str()]
    }

    /// Joints from the root to `link`, root first.
    fn path_to(&self, link: usize) -> Vec<usize> {
        let mut path = Vec::new();
        let mut l = link;
        while let Some(j) = self.parent_joint[l] {
            path.push(j);
            l = self.parent_of(j);
        }
        path.reverse();
        path
    }

    fn default_tip(&self) -> Result<usize> {
        let moving: Vec<usize> = (0..self.robot.joints.len())
            .filter(|&j| is_moving(&self.robot.joints[j].joint_type))
            .collect();
        if moving.is_empty() {
            return Err(err(
                "the robot has no revolute, continuous or prismatic joint",
            ));
        }
        // The deepest moving joint must have every other moving joint on its path.
        let deepest = *moving
            .iter()
            .max_by_key(|&&j| self.path_to(self.child_of(j)).len())
            .unwrap_or(&moving[0]);
        let path = self.path_to(self.child_of(deepest));
        if moving.iter().all(|j| path.contains(j)) {
            return Ok(self.child_of(deepest));
        }
        let leaves: Vec<&str> = (0..self.robot.links.len())
            .filter(|&l| self.children[l].is_empty())
            .map(|l| self.robot.links[l].name.as_str())
            .collect();
        Err(err(format!(
            "the moving joints lie on several branches; name the tip link (one of: {})",
            leaves.join(", ")
        )))
    }
}

fn build(robot: &urdf_rs::Robot, tip: Option<&str>) -> Result<Model> {
    for (what, count) in [("links", robot.links.len()), ("joints", robot.joints.len())] {
        if count > MAX_URDF_LINKS {
            return Err(err(format!(
                "the robot has {count} {what}; at most {MAX_URDF_LINKS} (MAX_URDF_LINKS) \
                 are allowed"
            )));
        }
    }
    let tree = Tree::new(robot)?;
    for j in &robot.joints {
        if j.mimic.is_some() {
            return Err(err(format!(
                "joint `{}`: mimic joints are not supported",
                j.name
            )));
        }
    }
    let tip = match tip {
        Some(name) => *tree
            .link_index
            .get(name)
            .ok_or_else(|| err(format!("tip link `{name}` is not in the URDF")))?,
        None => tree.default_tip()?,
    };
    let path = tree.path_to(tip);
    let on_chain: Vec<bool> = (0..robot.joints.len()).map(|j| path.contains(&j)).collect();
    let chain: Vec<usize> = path
        .iter()
        .copied()
        .filter(|&j| is_moving(&robot.joints[j].joint_type))
        .collect();
    for &j in &path {
        let joint = &robot.joints[j];
        if !is_moving(&joint.joint_type) && joint.joint_type != urdf_rs::JointType::Fixed {
            return Err(err(format!(
                "joint `{}`: {:?} joints are not supported",
                joint.name, joint.joint_type
            )));
        }
    }
    if chain.is_empty() {
        return Err(err(format!(
            "no moving joint between the root `{}` and the tip `{}`",
            robot.links[tree.root].name, robot.links[tip].name
        )));
    }
    if chain.len() > MAX_DOF {
        return Err(err(format!(
            "the chain from `{}` to `{}` has {} moving joints; at most {MAX_DOF} (MAX_DOF) \
             are allowed",
            robot.links[tree.root].name,
            robot.links[tip].name,
            chain.len()
        )));
    }

    // Owner body of every link (index into `chain`, None = base) and the link's pose in
    // the owner's URDF link frame. Off-chain moving joints are locked at q = 0.
    let n_links = robot.links.len();
    let mut owner: Vec<Option<usize>> = vec![None; n_links];
    let mut in_owner: Vec<Isometry3<f64>> = vec![Isometry3::identity(); n_links];
    let mut order = vec![tree.root];
    let mut k = 0;
    while k < order.len() {
        let l = order[k];
        k += 1;
        for &j in &tree.children[l] {
            let joint = &robot.joints[j];
            let c = tree.child_of(j);
            let origin = finite_pose(&format!("joint `{}`", joint.name), &joint.origin)?;
            if on_chain[j] && is_moving(&joint.joint_type) {
                owner[c] = chain.iter().position(|&x| x == j);
                in_owner[c] = Isometry3::identity();
            } else {
                owner[c] = owner[l];
                in_owner[c] = in_owner[l] * origin;
            }
            order.push(c);
        }
    }

    // Merge every link's inertial into its owner (URDF link frame of the owner).
    let n = chain.len();
    let mut bodies = vec![Inertial::zero(); n];
    for l in 0..n_links {
        if let Some(b) = owner[l] {
            let inertial = link_inertial(&robot.links[l])?.transformed(&in_owner[l]);
            bodies[b] = bodies[b].merged(&inertial);
        }
    }

    // Chain joints: placement from the previous body's link frame, axis aligned with z.
    let mut joints = Vec::with_capacity(n);
    let mut prev_align = Rotation3::identity();
    for (b, &j) in chain.iter().enumerate() {
        let joint = &robot.joints[j];
        let parent = tree.parent_of(j);
        let origin = finite_pose(&format!("joint `{}`", joint.name), &joint.origin)?;
        let from_prev = in_owner[parent] * origin; // parent link in previous owner frame
        let axis = Vector3::from(joint.axis.xyz.0);
        if !axis.iter().all(|v| v.is_finite()) || !axis.norm().is_finite() || axis.norm() < 1e-12 {
            return Err(err(format!(
                "joint `{}`: axis must be a non-zero finite vector",
                joint.name
            )));
        }
        let align = align_z_to(&Unit::new_normalize(axis));
        let align_iso = Isometry3::from_parts(
            Translation3::identity(),
            UnitQuaternion::from_rotation_matrix(&align),
        );
        let prev_iso = Isometry3::from_parts(
            Translation3::identity(),
            UnitQuaternion::from_rotation_matrix(&prev_align),
        );
        let placement = prev_iso.inverse() * from_prev * align_iso;
        let kind = match joint.joint_type {
            urdf_rs::JointType::Prismatic => JointKind::Prismatic,
            _ => JointKind::Revolute,
        };
        let lim = &joint.limit;
        for (name, v) in [
            ("lower", lim.lower),
            ("upper", lim.upper),
            ("effort", lim.effort),
            ("velocity", lim.velocity),
        ] {
            if v.is_nan() {
                return Err(err(format!("joint `{}`: limit {name} is NaN", joint.name)));
            }
        }
        let limits = if joint.joint_type == urdf_rs::JointType::Continuous {
            None
        } else if lim.lower.is_finite() && lim.upper.is_finite() && lim.lower < lim.upper {
            Some([lim.lower, lim.upper])
        } else if lim.lower == lim.upper || (!lim.lower.is_finite() && !lim.upper.is_finite()) {
            None
        } else {
            return Err(err(format!(
                "joint `{}`: limit lower {} > upper {}",
                joint.name, lim.lower, lim.upper
            )));
        };
        let positive = |v: f64| (v.is_finite() && v > 0.0).then_some(v);
        if let Some(d) = &joint.dynamics {
            for (name, v, max) in [
                ("damping", d.damping, MAX_JOINT_VISCOUS),
                ("friction", d.friction, MAX_JOINT_TORQUE),
            ] {
                if !(v.is_finite() && (0.0..=max).contains(&v)) {
                    return Err(err(format!(
                        "joint `{}`: dynamics {name} must be finite, >= 0 and <= {max:e}, got {}",
                        joint.name,
                        Num(v)
                    )));
                }
            }
        }
        let drive = match &joint.dynamics {
            Some(d) => Drive {
                gear_ratio: 1.0,
                motor_inertia: 0.0,
                viscous: d.damping,
                coulomb: [d.friction, -d.friction],
            },
            None => Drive::default(),
        };
        joints.push(JointSpec {
            name: joint.name.clone(),
            link_name: joint.child.link.clone(),
            kind,
            placement,
            inertial: bodies[b].transformed(&align_iso.inverse()),
            link_frame: align_iso.inverse(),
            limits,
            velocity_limit: positive(lim.velocity),
            effort_limit: positive(lim.effort),
            drive,
            motor: None,
        });
        prev_align = align;
    }
    let last_align = Isometry3::from_parts(
        Translation3::identity(),
        UnitQuaternion::from_rotation_matrix(&prev_align),
    );
    let tool = last_align.inverse() * in_owner[tip];
    Model::from_spec(ModelSpec {
        name: robot.name.clone(),
        gravity: Vector3::new(0.0, 0.0, -9.81),
        base: Isometry3::identity(),
        tool,
        joints,
        poses: Default::default(),
        gravity_only: false,
    })
}
