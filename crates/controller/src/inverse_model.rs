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
    /// Whether [`InverseModel::predict_with_uncertainty`] is supported (the learners:
    /// yes; analytic models: no). A controller with a confidence blend
    /// ([`crate::blend`]) refuses a law whose model does not support it.
    fn reports_uncertainty(&self) -> bool {
        false
    }
    /// Predicts `y = f(x)` and the model's own uncertainty `std` (a standard deviation
    /// per output, in output units, `>= 0`, infinite where the model knows nothing; see
    /// [`crate::blend`] for what each learner reports). Must not allocate. Returns
    /// `false`, leaving `y` and `std` unspecified, when not supported (the default).
    fn predict_with_uncertainty(
        &mut self,
        _x: &[f64],
        _y: &mut [f64],
        _std: &mut [f64],
    ) -> Result<bool> {
        Ok(false)
    }
    /// The model as [`std::any::Any`], so that a caller can reach the concrete model
    /// inside a [`crate::Law`] after a run (e.g. a learner's statistics:
    /// `m.as_any().and_then(|a| a.downcast_ref::<SogpModel>())`). `None` (the default)
    /// for models that do not offer it; the learners of this crate do.
    ///
    /// [`SogpModel`]: crate::SogpModel
    fn as_any(&self) -> Option<&dyn std::any::Any> {
        None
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
    /// `model` without Coulomb friction, for derivatives (the sign law has none).
    smooth: Model,
    ws: Workspace,
    output: Output,
    xp: Vec<f64>,
    y1: Vec<f64>,
    y2: Vec<f64>,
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
        let n = model.dof();
        Ok(Self {
            smooth: model.without_coulomb(),
            model,
            ws,
            output,
            xp: vec![0.0; 3 * n],
            y1: vec![0.0; n],
            y2: vec![0.0; n],
        })
    }

    /// The Jacobian `d f / d x` (row-major, `n x 3n`) at `x = [q, qd, qdd]`, for learner
    /// priors (thesis 5.2). Coulomb friction is left out of the derivative: its sign law
    /// has zero slope except at `qd = 0`, where a finite difference would see the jump
    /// as a huge slope. Central differences of the rest, step `1e-6`. Never allocates.
    pub fn slope(&mut self, x: &[f64], jac: &mut [f64]) -> Result<()> {
        let n = self.model.dof();
        if x.len() != 3 * n || jac.len() != 3 * n * n {
            return Err(crate::error::ControlError::BadInput {
                name: "x or jac",
                reason: "wrong length",
            });
        }
        let h = 1e-6;
        for k in 0..3 * n {
            self.xp.copy_from_slice(x);
            self.xp[k] = x[k] + h;
            eval(
                &self.smooth,
                &mut self.ws,
                self.output,
                &self.xp,
                &mut self.y1,
            )?;
            self.xp[k] = x[k] - h;
            eval(
                &self.smooth,
                &mut self.ws,
                self.output,
                &self.xp,
                &mut self.y2,
            )?;
            for i in 0..n {
                jac[i * 3 * n + k] = (self.y1[i] - self.y2[i]) / (2.0 * h);
            }
        }
        Ok(())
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
        eval(&self.model, &mut self.ws, self.output, x, y)
    }
}

/// `f(x)` of `model` for `x = [q, qd, qdd]`.
fn eval(model: &Model, ws: &mut Workspace, output: Output, x: &[f64], y: &mut [f64]) -> Result<()> {
    let n = model.dof();
    let (q, rest) = x.split_at(n);
    let (qd, qdd) = rest.split_at(n);
    match output {
        Output::Torque => inverse_dynamics(model, ws, q, qd, qdd, y)?,
        Output::Voltage if model.is_gravity_only() => {
            // The gravity prior of a voltage-driven arm: the voltage that holds it.
            motor_voltages_gravity(model, ws, q, y)?
        }
        Output::Voltage => motor_voltages(model, ws, q, qd, qdd, y)?,
    }
    Ok(())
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
