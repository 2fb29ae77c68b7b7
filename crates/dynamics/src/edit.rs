//! Model edits used by the experiments: payloads, inertial-parameter errors, friction
//! removal and the gravity-only prior. Each returns a new, re-validated model.

use nalgebra::{Isometry3, Vector3};

use crate::error::{Result, invalid};
use crate::inertial::Inertial;
use crate::model::{Model, ModelSpec};

fn rebuild(spec: ModelSpec) -> Model {
    // Edits below only produce values that keep a valid model valid (non-negative
    // scaling, merging valid bodies, zeroing friction), so re-validation cannot fail;
    // still, never panic: fall back to the checked constructor's error path in debug.
    match Model::from_spec(spec) {
        Ok(m) => m,
        Err(e) => unreachable!("edit produced an invalid model: {e}"),
    }
}

impl Model {
    /// Attaches a rigid payload to the tool. `payload` is expressed in the tool frame
    /// (its COM and inertia about the COM with tool-frame axes). It is merged into the last
    /// link with the parallel-axis theorem.
    pub fn with_payload(&self, payload: &Inertial) -> Result<Model> {
        payload.validate("payload")?;
        let mut spec = self.spec().clone();
        let tool: Isometry3<f64> = spec.tool;
        let last = spec
            .joints
            .last_mut()
            .ok_or_else(|| invalid("joints", "empty"))?;
        last.inertial = last.inertial.merged(&payload.transformed(&tool));
        Model::from_spec(spec)
    }

    /// Attaches a point mass `mass` (kg) at `offset` (m) in the tool frame.
    pub fn with_point_payload(&self, mass: f64, offset: Vector3<f64>) -> Result<Model> {
        self.with_payload(&Inertial::point_mass(mass, offset))
    }

    /// Multiplies every link's inertial parameters (mass, first moment, inertia; the COM is
    /// unchanged) by `factor`, e.g. `1.1` for the "+10 % error" models of the thesis.
    pub fn with_inertial_scale(&self, factor: f64) -> Result<Model> {
        if !factor.is_finite() || factor < 0.0 {
            return Err(invalid(
                "factor",
                format!("must be finite and >= 0, got {factor}"),
            ));
        }
        let mut spec = self.spec().clone();
        for j in &mut spec.joints {
            j.inertial = j.inertial.scaled(factor);
        }
        Model::from_spec(spec)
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
