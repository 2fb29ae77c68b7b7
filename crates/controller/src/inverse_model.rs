//! The inverse models a controller can use: anything that maps the joint state
//! `x = [q, qd, qdd]` (length `3 n`) to the command `y` (torques, or motor voltages for
//! voltage-driven arms; length `n`).
//!
//! The analytic rigid-body model ([`RbdModel`], possibly with wrong parameters, or
//! gravity only) and every learner implement [`InverseModel`], so each control law takes
//! any of them.

use invdyn_dynamics::{Model, Workspace, inverse_dynamics, motor_voltages};
use serde::{Deserialize, Serialize};

use crate::error::{Result, invalid};

/// A map from `x = [q, qd, qdd]` to a joint command.
pub trait InverseModel: Send {
    /// A short name for reports (`"rbd"`, `"lwpr"`, ...).
    fn name(&self) -> &'static str;
    /// Length of `x` (`3 n`).
    fn input_dim(&self) -> usize;
    /// Length of `y` (`n`).
    fn output_dim(&self) -> usize;
    /// Predicts `y = f(x)`. Must not allocate.
    fn predict(&mut self, x: &[f64], y: &mut [f64]) -> Result<()>;
    /// Whether [`InverseModel::update`] learns anything.
    fn learns(&self) -> bool {
        false
    }
    /// Learns from one sample. Must not allocate. Analytic models ignore it.
    fn update(&mut self, _x: &[f64], _y: &[f64]) -> Result<()> {
        Ok(())
    }
    /// One bounded step of background work (e.g. one NCG step of hyperparameter
    /// optimisation). Returns `true` while more work is pending.
    fn background_step(&mut self) -> Result<bool> {
        Ok(false)
    }
    /// Whether the model has background work to do at all.
    fn has_background_work(&self) -> bool {
        false
    }
}

/// What an analytic model outputs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Output {
    /// Joint torques from the full inverse dynamics (rigid body, armature, friction).
    #[default]
    Torque,
    /// Motor voltages through the inverse of (2.29).
    Voltage,
}

/// The rigid-body model of the dynamics crate as an [`InverseModel`]. Edit the model
/// first for the thesis' variants: parameter errors (`with_inertial_scale`), unknown
/// payloads, no friction, or the gravity prior (`gravity_only`).
#[derive(Debug, Clone)]
pub struct RbdModel {
    model: Model,
    ws: Workspace,
    output: Output,
}

impl RbdModel {
    /// Wraps `model`; voltage output needs motor constants on every joint.
    pub fn new(model: Model, output: Output) -> Result<Self> {
        if output == Output::Voltage && !model.has_motors() {
            return Err(invalid(
                "output",
                format!(
                    "voltage output needs DC-motor constants on every joint of `{}`",
                    model.name()
                ),
            ));
        }
        let ws = Workspace::new(&model);
        Ok(Self { model, ws, output })
    }

    /// The wrapped model.
    pub fn model(&self) -> &Model {
        &self.model
    }
}

impl InverseModel for RbdModel {
    fn name(&self) -> &'static str {
        if self.model.is_gravity_only() {
            "gravity"
        } else {
            "rbd"
        }
    }
    fn input_dim(&self) -> usize {
        3 * self.model.dof()
    }
    fn output_dim(&self) -> usize {
        self.model.dof()
    }
    fn predict(&mut self, x: &[f64], y: &mut [f64]) -> Result<()> {
        let n = self.model.dof();
        if x.len() != 3 * n {
            return Err(crate::error::ControlError::BadInput {
                name: "x",
                reason: "wrong length",
            });
        }
        let (q, rest) = x.split_at(n);
        let (qd, qdd) = rest.split_at(n);
        match self.output {
            Output::Torque => inverse_dynamics(&self.model, &mut self.ws, q, qd, qdd, y)?,
            Output::Voltage => {
                if self.model.is_gravity_only() {
                    // The gravity prior of a voltage-driven arm: the voltage that holds it.
                    motor_voltages_gravity(&self.model, &mut self.ws, q, y)?
                } else {
                    motor_voltages(&self.model, &mut self.ws, q, qd, qdd, y)?
                }
            }
        }
        Ok(())
    }
}

/// Voltages that hold the arm against gravity: `v = (r_a / (g_r k_m)) G(q)`.
fn motor_voltages_gravity(
    model: &Model,
    ws: &mut Workspace,
    q: &[f64],
    v: &mut [f64],
) -> Result<()> {
    invdyn_dynamics::gravity_torque(model, ws, q, v)?;
    for (i, j) in model.joints().iter().enumerate() {
        if let Some(m) = &j.motor {
            v[i] /= m.torque_per_volt(&j.drive);
        }
    }
    Ok(())
}
