//! Model edits used by the experiments: payloads, parameter errors
//! ([`Model::with_parameter_error`], the one edit every "+x % error" model is made
//! with), friction removal and the gravity-only prior. Each returns a new, re-validated
//! model.

use nalgebra::{Isometry3, Vector3};

use crate::error::{DynamicsError, Num, Result, invalid};
use crate::inertial::Inertial;
use crate::model::{Model, ModelSpec};

/// Prefixes the reason of an invalid-parameter error with what the edit did.
fn in_context(e: DynamicsError, what: &str) -> DynamicsError {
    match e {
        DynamicsError::InvalidParameter { field, reason } => DynamicsError::InvalidParameter {
            field,
            reason: format!("{reason} ({what})"),
        },
        other => other,
    }
}

fn rebuild(spec: ModelSpec) -> Model {
    // Edits below only zero friction or armature or set the gravity-only flag, which
    // keeps a valid model valid, so re-validation cannot fail; should it ever, the edit
    // still does not panic: the spec (all of whose values come from a validated model) is
    // taken as it is.
    match Model::from_spec(spec.clone()) {
        Ok(m) => m,
        Err(_) => Model::from_valid_spec(spec),
    }
}

/// Which parameters [`Model::with_parameter_error`] multiplies by `1 + error`. Each
/// target is explicit; the constants name the combinations the experiments use.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ParameterError {
    /// Every link mass.
    pub masses: bool,
    /// Every link's centre of mass (its coordinates in the link frame; with `masses`
    /// the first moments `m c` scale by `(1 + error)^2`).
    pub centres_of_mass: bool,
    /// Every link's inertia tensor about its centre of mass.
    pub inertias: bool,
    /// Every joint's viscous coefficient and both Coulomb levels.
    pub friction: bool,
    /// Every joint's rotor (motor armature) inertia `J_m`.
    pub rotor_inertia: bool,
}

impl ParameterError {
    /// Masses and inertias, centres of mass kept: [`Model::with_inertial_scale`].
    pub const MASS_AND_INERTIA: Self = Self {
        masses: true,
        centres_of_mass: false,
        inertias: true,
        friction: false,
        rotor_inertia: false,
    };
    /// Masses, centres of mass and inertias: chapter 4's "+1 % / +5 % error" models.
    pub const INERTIAL: Self = Self {
        centres_of_mass: true,
        ..Self::MASS_AND_INERTIA
    };
    /// [`ParameterError::INERTIAL`] and friction: chapter 5's erroneous priors (rotor
    /// inertias kept).
    pub const INERTIAL_AND_FRICTION: Self = Self {
        friction: true,
        ..Self::INERTIAL
    };
    /// Every target: chapter 6's erroneous models. Motor electrical constants are never
    /// edited (they come from the manufacturer's sheet in the thesis).
    pub const ALL: Self = Self {
        rotor_inertia: true,
        ..Self::INERTIAL_AND_FRICTION
    };
}

/// Per-joint relative errors of each parameter group, for
/// [`Model::with_link_errors`]: each vector is empty (that group is exact) or has one
/// error per joint (`0.1`: +10 %).
#[derive(Debug, Clone, Default, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct LinkErrors {
    /// Each link's mass.
    pub masses: Vec<f64>,
    /// Each link's centre of mass (its coordinates in the link frame).
    pub centres_of_mass: Vec<f64>,
    /// Each link's inertia tensor about its centre of mass.
    pub inertias: Vec<f64>,
    /// Each joint's viscous coefficient and both Coulomb levels.
    pub friction: Vec<f64>,
    /// Each joint's rotor (motor armature) inertia.
    pub rotor_inertia: Vec<f64>,
}

impl LinkErrors {
    /// The groups: name, errors and the one target each scales.
    fn groups(&self) -> [(&'static str, &[f64], ParameterError); 5] {
        let only = ParameterError::default();
        [
            (
                "masses",
                &self.masses,
                ParameterError {
                    masses: true,
                    ..only
                },
            ),
            (
                "centres_of_mass",
                &self.centres_of_mass,
                ParameterError {
                    centres_of_mass: true,
                    ..only
                },
            ),
            (
                "inertias",
                &self.inertias,
                ParameterError {
                    inertias: true,
                    ..only
                },
            ),
            (
                "friction",
                &self.friction,
                ParameterError {
                    friction: true,
                    ..only
                },
            ),
            (
                "rotor_inertia",
                &self.rotor_inertia,
                ParameterError {
                    rotor_inertia: true,
                    ..only
                },
            ),
        ]
    }
}

/// Multiplies the parameters of joint `j` that `targets` names by `f`.
fn scale_joint(j: &mut crate::model::JointSpec, targets: ParameterError, f: f64) {
    let i = &mut j.inertial;
    if targets.masses {
        i.mass *= f;
    }
    if targets.centres_of_mass {
        i.com *= f;
    }
    if targets.inertias {
        i.inertia *= f;
    }
    if targets.friction {
        j.drive.viscous *= f;
        j.drive.coulomb = [j.drive.coulomb[0] * f, j.drive.coulomb[1] * f];
    }
    if targets.rotor_inertia {
        j.drive.motor_inertia *= f;
    }
}

/// `spec` as a model; an invalid one is an error on the edit's parameter `name`.
fn revalidated(spec: ModelSpec, name: &str, what: &str) -> Result<Model> {
    Model::from_spec(spec).map_err(|e| match e {
        DynamicsError::InvalidParameter { field, reason } => {
            invalid(name, format!("{what} makes `{field}` invalid: {reason}"))
        }
        other => other,
    })
}

impl Model {
    /// The model with the parameters `targets` names multiplied by `1 + error` (e.g.
    /// `0.1` for "+10 % error"; `-1 < error`, finite). `error = 0` returns the same
    /// model. The result must be physical: an error that takes a mass above
    /// [`crate::limits::MAX_LINK_MASS`] (or a centre of mass, an inertia beyond its
    /// limit) is refused, naming `error` and the parameter.
    pub fn with_parameter_error(&self, error: f64, targets: ParameterError) -> Result<Model> {
        if !(error.is_finite() && error > -1.0) {
            return Err(invalid(
                "error",
                format!("must be finite and > -1, got {}", Num(error)),
            ));
        }
        if error == 0.0 {
            return Ok(self.clone());
        }
        self.scaled_parameters(
            1.0 + error,
            targets,
            "error",
            &format!("an error of {}", Num(error)),
        )
    }

    /// The model with the parameters `targets` names multiplied by `f`, re-validated;
    /// an invalid result is an error on the edit's own parameter `name` ("`what` makes
    /// `<field>` invalid: ...").
    fn scaled_parameters(
        &self,
        f: f64,
        targets: ParameterError,
        name: &str,
        what: &str,
    ) -> Result<Model> {
        let mut spec = self.spec().clone();
        for j in &mut spec.joints {
            scale_joint(j, targets, f);
        }
        revalidated(spec, name, what)
    }

    /// The model with each joint's parameters multiplied by its own `1 + error`, group by
    /// group ([`LinkErrors`]: one error per joint, or none, for the masses, centres of
    /// mass, inertias, friction and rotor inertias): the samples of a Monte Carlo study
    /// over an "error set" (thesis 7.2.1). Every error must be finite and `> -1`; the
    /// result must be physical, or the error names the group and joint (`masses[2]`).
    pub fn with_link_errors(&self, errors: &LinkErrors) -> Result<Model> {
        let n = self.dof();
        let groups = errors.groups();
        for (group, values, _) in &groups {
            if !values.is_empty() && values.len() != n {
                return Err(invalid(
                    *group,
                    format!("has {} errors, the model has {n} joints", values.len()),
                ));
            }
            if let Some((i, e)) = values
                .iter()
                .enumerate()
                .find(|(_, e)| !(e.is_finite() && **e > -1.0))
            {
                return Err(invalid(
                    format!("{group}[{i}]"),
                    format!("must be finite and > -1, got {}", Num(*e)),
                ));
            }
        }
        let mut spec = self.spec().clone();
        for (group, values, target) in &groups {
            for (i, (j, e)) in spec.joints.iter_mut().zip(values.iter()).enumerate() {
                scale_joint(j, *target, 1.0 + e);
                // Each group's edit is checked on its own, so the error names it.
                let field = format!("joint[{i}] ({})", j.name);
                let checked = j
                    .inertial
                    .validate_in_chain(&format!("{field}.inertial"))
                    .and_then(|()| j.drive.validate(&format!("{field}.drive")));
                if let Err(err) = checked {
                    return Err(match err {
                        DynamicsError::InvalidParameter { field, reason } => invalid(
                            format!("{group}[{i}]"),
                            format!("an error of {} makes `{field}` invalid: {reason}", Num(*e)),
                        ),
                        other => other,
                    });
                }
            }
        }
        revalidated(spec, "errors", "the link errors")
    }

    /// Attaches a rigid payload to the tool. `payload` is expressed in the tool frame
    /// (its COM and inertia about the COM with tool-frame axes). It is merged into the last
    /// link with the parallel-axis theorem.
    ///
    /// The payload must be a physical body ([`Inertial::validate`], named `payload`: a
    /// mass of 1e308 or NaN is refused), and so must the last link with it (its mass at
    /// most [`crate::limits::MAX_LINK_MASS`]).
    pub fn with_payload(&self, payload: &Inertial) -> Result<Model> {
        payload.validate("payload")?;
        let mut spec = self.spec().clone();
        let tool: Isometry3<f64> = spec.tool;
        let last = spec
            .joints
            .last_mut()
            .ok_or_else(|| invalid("joints", "empty"))?;
        last.inertial = last.inertial.merged(&payload.transformed(&tool));
        Model::from_spec(spec).map_err(|e| in_context(e, "with the payload attached"))
    }

    /// Attaches a point mass `mass` (kg) at `offset` (m) in the tool frame.
    pub fn with_point_payload(&self, mass: f64, offset: Vector3<f64>) -> Result<Model> {
        self.with_payload(&Inertial::point_mass(mass, offset))
    }

    /// Multiplies every link's mass and inertia (so also its first moment; the COM is
    /// unchanged) by `factor`, e.g. `1.1` for a "+10 % error" model: the edit of
    /// [`Model::with_parameter_error`] with [`ParameterError::MASS_AND_INERTIA`] and
    /// `error = factor - 1`, also for `factor = 0`.
    ///
    /// The scaled model must be physical: a factor that takes a mass above
    /// [`crate::limits::MAX_LINK_MASS`] (or an inertia above `MAX_LINK_INERTIA`) is an
    /// error naming `factor` and the link.
    pub fn with_inertial_scale(&self, factor: f64) -> Result<Model> {
        if !factor.is_finite() || factor < 0.0 {
            return Err(invalid(
                "factor",
                format!("must be finite and >= 0, got {}", Num(factor)),
            ));
        }
        self.scaled_parameters(
            factor,
            ParameterError::MASS_AND_INERTIA,
            "factor",
            &format!("scaling by {}", Num(factor)),
        )
    }

    /// The same model with viscous and Coulomb friction removed (armature kept).
    pub fn without_friction(&self) -> Model {
        let mut spec = self.spec().clone();
        for j in &mut spec.joints {
            j.drive.viscous = 0.0;
            j.drive.coulomb = [0.0, 0.0];
        }
        rebuild(spec)
    }

    /// The same model with Coulomb friction removed (viscous friction and armature kept).
    pub fn without_coulomb(&self) -> Model {
        let mut spec = self.spec().clone();
        for j in &mut spec.joints {
            j.drive.coulomb = [0.0, 0.0];
        }
        rebuild(spec)
    }

    /// The same model with the motor armature inertias removed.
    pub fn without_armature(&self) -> Model {
        let mut spec = self.spec().clone();
        for j in &mut spec.joints {
            j.drive.motor_inertia = 0.0;
        }
        rebuild(spec)
    }

    /// The "gravity prior" of thesis chapter 5: a model whose
    /// [`crate::inverse_dynamics`] returns the gravity load `G(q)` (2.22) alone, for any
    /// `qd`, `qdd`. Forward dynamics is refused on such a model.
    pub fn gravity_only(&self) -> Model {
        let mut spec = self.spec().clone();
        spec.gravity_only = true;
        rebuild(spec)
    }

    /// The same model with another gravity vector (world frame).
    pub fn with_gravity(&self, gravity: Vector3<f64>) -> Result<Model> {
        let mut spec = self.spec().clone();
        spec.gravity = gravity;
        Model::from_spec(spec)
    }

    /// The same model with another tool frame (pose in the last body frame is kept
    /// relative: `tool` is given in the current tool frame).
    pub fn with_tool_offset(&self, offset: Isometry3<f64>) -> Result<Model> {
        let mut spec = self.spec().clone();
        spec.tool *= offset;
        Model::from_spec(spec)
    }
}

/// Where the tool of a [`Model::reduced`] model sits.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ReducedTool {
    /// The original tool frame, carried by the locked joints.
    Original,
    /// The link frame of link `i` (0-based, as [`crate::kinematics::link_pose`]), e.g. the
    /// DH frame `{4}` of the CRS A460 (link 3) whose origin is the wrist centre.
    LinkFrame(usize),
}

/// Pose of body `k` relative to body `from` with the joints in between at `q`.
fn relative_pose(
    model: &Model,
    from: usize,
    k: usize,
    q_of: impl Fn(usize) -> f64,
) -> Isometry3<f64> {
    let mut t = Isometry3::identity();
    for j in from + 1..=k {
        let spec = &model.joints()[j];
        let motion = match spec.kind {
            crate::model::JointKind::Revolute => Isometry3::rotation(Vector3::z() * q_of(j)),
            crate::model::JointKind::Prismatic => Isometry3::translation(0.0, 0.0, q_of(j)),
        };
        t = t * spec.placement * motion;
    }
    t
}

impl Model {
    /// Keeps the first `keep` joints and locks the others at `q_locked` (one value per
    /// locked joint): their bodies are merged into the last kept body (parallel-axis
    /// theorem), their drives dropped. Chapter 6 controls only joints 1-3 of the CRS A460,
    /// with the wrist locked and the controlled point at the wrist centre:
    /// `crs.reduced(3, &[0.0; 3], ReducedTool::LinkFrame(3))`.
    pub fn reduced(&self, keep: usize, q_locked: &[f64], tool: ReducedTool) -> Result<Model> {
        let n = self.dof();
        if keep == 0 || keep > n {
            return Err(invalid("keep", format!("must be in 1..={n}, got {keep}")));
        }
        crate::error::check_vec("q_locked", q_locked, n - keep)?;
        let last = keep - 1;
        let q_of = |j: usize| q_locked[j - keep];
        let mut spec = self.spec().clone();
        let mut body = spec.joints[last].inertial;
        for k in keep..n {
            let t = relative_pose(self, last, k, q_of);
            body = body.merged(&self.joints()[k].inertial.transformed(&t));
        }
        let tool_pose = match tool {
            ReducedTool::Original => relative_pose(self, last, n - 1, q_of) * self.tool(),
            ReducedTool::LinkFrame(i) => {
                if i < last || i >= n {
                    return Err(invalid(
                        "tool",
                        format!("link frame {i} is not in {last}..{n}"),
                    ));
                }
                relative_pose(self, last, i, q_of) * self.joints()[i].link_frame
            }
        };
        spec.joints.truncate(keep);
        spec.joints[last].inertial = body;
        spec.tool = tool_pose;
        let poses = std::mem::take(&mut spec.poses);
        spec.poses = poses
            .into_iter()
            .map(|(k, mut v)| {
                v.truncate(keep);
                (k, v)
            })
            .collect();
        Model::from_spec(spec)
    }
}
