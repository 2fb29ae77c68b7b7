//! The simulated arm: a fixed-step integration of the true plant's forward dynamics.
//!
//! The plant owns its own [`Model`] (true parameters, payload, friction): whatever model a
//! controller uses is separate, which is the point of the thesis' experiments. Each call
//! of [`Plant::step`] holds the command constant (zero-order hold) over one control
//! period `dt` and integrates it with `substeps` steps of the chosen [`Integrator`].
//!
//! Actuation is by joint torque, or by motor voltage through the DC-motor model (2.29) for
//! arms whose joints carry motor constants (the CRS A460 of chapter 6). Commands are
//! saturated at the torque limits (torque mode) or at each motor's `v_max` (voltage mode)
//! before they reach the arm; [`Plant::applied`] returns what was actually applied.

use invdyn_dynamics::{
    DynamicsError, Inertial, Model, Workspace, forward_dynamics_full, inverse_dynamics,
    kinetic_energy, potential_energy,
};
use serde::{Deserialize, Serialize};

use crate::error::{Num, Result, SimError, check_dt, invalid, positive};
use crate::friction::CoulombModel;
use crate::integrator::Integrator;
use crate::limits::MAX_SUBSTEPS;

/// What the controller commands.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Actuation {
    /// Joint torques (N m), as in thesis chapters 4-5.
    #[default]
    Torque,
    /// Motor voltages (V) through (2.29), as on the CRS A460 of chapter 6.
    Voltage,
}

/// Settings of a [`Plant`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PlantConfig {
    /// Control period, s (1 ms: the thesis' 1 kHz loop), finite and in
    /// `[MIN_DT, MAX_DT]` ([`crate::limits`]).
    pub dt: f64,
    /// Integrator sub-steps per control period, `1..=MAX_SUBSTEPS`.
    pub substeps: usize,
    /// Integration scheme.
    pub integrator: Integrator,
    /// Torque or voltage input.
    pub actuation: Actuation,
    /// Coulomb friction of the plant (viscous friction always follows the model).
    pub coulomb: CoulombModel,
    /// Torque limits per joint (N m), torque mode, each `> 0` (infinity: unlimited).
    /// `None`: the model's effort limits where it has them, else unlimited.
    pub torque_limits: Option<Vec<f64>>,
    /// Voltage limits per joint (V), voltage mode, each `> 0`. `None`: each motor's
    /// `v_max`.
    pub voltage_limits: Option<Vec<f64>>,
}

impl Default for PlantConfig {
    fn default() -> Self {
        Self {
            dt: 1e-3,
            substeps: 1,
            integrator: Integrator::Rk4,
            actuation: Actuation::Torque,
            coulomb: CoulombModel::default(),
            torque_limits: None,
            voltage_limits: None,
        }
    }
}

/// A simulated manipulator.
#[derive(Debug, Clone)]
pub struct Plant {
    config: PlantConfig,
    /// The true plant as given (friction parameters included).
    model: Model,
    /// The model without payload, for [`Plant::detach_payload`].
    unloaded: Model,
    /// `model` without friction: friction is applied by the plant's own law.
    fd_model: Model,
    ws: Workspace,
    limits: Vec<f64>,
    t: f64,
    steps: u64,
    q: Vec<f64>,
    qd: Vec<f64>,
    qdd: Vec<f64>,
    applied: Vec<f64>,
    // RK4 scratch
    q_tmp: Vec<f64>,
    qd_tmp: Vec<f64>,
    k_q: [Vec<f64>; 4],
    k_qd: [Vec<f64>; 4],
    tau_tmp: Vec<f64>,
    // State before the current step, restored when the step fails.
    saved_q: Vec<f64>,
    saved_qd: Vec<f64>,
    saved_qdd: Vec<f64>,
    saved_applied: Vec<f64>,
}

impl Plant {
    /// A plant of `model` at rest in the zero configuration.
    ///
    /// The whole configuration is checked first (see [`crate::limits`]): `dt` finite in
    /// `[MIN_DT, MAX_DT]`, `substeps` in `1..=MAX_SUBSTEPS`, a finite positive Coulomb
    /// velocity scale, one limit per joint, each `> 0` (NaN refused, infinity meaning
    /// unlimited), and voltage input only for a model with motors. The model itself is
    /// already validated (at most `MAX_DOF` joints).
    pub fn new(model: Model, config: PlantConfig) -> Result<Self> {
        check_dt("dt", config.dt)?;
        if config.substeps == 0 || config.substeps > MAX_SUBSTEPS {
            return Err(invalid(
                "substeps",
                format!(
                    "must be in 1..={MAX_SUBSTEPS} (MAX_SUBSTEPS), got {}",
                    config.substeps
                ),
            ));
        }
        if let CoulombModel::Smooth { velocity_scale } = config.coulomb {
            positive("coulomb.velocity_scale", velocity_scale)?;
        }
        let n = model.dof();
        for (name, given) in [
            ("torque_limits", &config.torque_limits),
            ("voltage_limits", &config.voltage_limits),
        ] {
            if let Some(l) = given {
                if l.len() != n {
                    return Err(invalid(
                        name,
                        format!("has {} values for a {n}-joint model", l.len()),
                    ));
                }
                if let Some(i) = l.iter().position(|v| v.is_nan() || *v <= 0.0) {
                    return Err(invalid(
                        format!("{name}[{i}]"),
                        format!("must be > 0 (infinity: unlimited), got {}", Num(l[i])),
                    ));
                }
            }
        }
        let limits = match config.actuation {
            Actuation::Torque => match &config.torque_limits {
                Some(l) => l.clone(),
                None => model
                    .joints()
                    .iter()
                    .map(|j| j.effort_limit.unwrap_or(f64::INFINITY))
                    .collect(),
            },
            Actuation::Voltage => {
                if !model.has_motors() {
                    return Err(invalid(
                        "actuation",
                        format!(
                            "voltage input needs DC-motor constants on every joint of `{}`",
                            model.name()
                        ),
                    ));
                }
                match &config.voltage_limits {
                    Some(l) => l.clone(),
                    None => model
                        .joints()
                        .iter()
                        .map(|j| j.motor.map_or(f64::INFINITY, |m| m.v_max))
                        .collect(),
                }
            }
        };
        if limits.len() != n {
            return Err(invalid(
                "limits",
                format!("{} values for a {n}-joint model", limits.len()),
            ));
        }
        if let Some(i) = limits.iter().position(|l| l.is_nan() || *l <= 0.0) {
            return Err(invalid(
                format!("limits[{i}]"),
                format!("must be > 0 (infinity: unlimited), got {}", Num(limits[i])),
            ));
        }
        let fd_model = model.without_friction();
        let ws = Workspace::new(&model);
        let z = || vec![0.0; n];
        Ok(Self {
            config,
            unloaded: model.clone(),
            model,
            fd_model,
            ws,
            limits,
            t: 0.0,
            steps: 0,
            q: z(),
            qd: z(),
            qdd: z(),
            applied: z(),
            q_tmp: z(),
            qd_tmp: z(),
            k_q: [z(), z(), z(), z()],
            k_qd: [z(), z(), z(), z()],
            tau_tmp: z(),
            saved_q: z(),
            saved_qd: z(),
            saved_qdd: z(),
            saved_applied: z(),
        })
    }

    /// The settings.
    pub fn config(&self) -> &PlantConfig {
        &self.config
    }

    /// The true plant model (with the payload if one is attached).
    pub fn model(&self) -> &Model {
        &self.model
    }

    /// Number of joints.
    pub fn dof(&self) -> usize {
        self.q.len()
    }

    /// Simulated time, s.
    pub fn time(&self) -> f64 {
        self.t
    }

    /// Control periods simulated since the last reset.
    pub fn steps(&self) -> u64 {
        self.steps
    }

    /// Joint positions.
    pub fn q(&self) -> &[f64] {
        &self.q
    }

    /// Joint velocities.
    pub fn qd(&self) -> &[f64] {
        &self.qd
    }

    /// Joint accelerations at the start of the last step (what an ideal accelerometer
    /// would have read with the command held).
    pub fn qdd(&self) -> &[f64] {
        &self.qdd
    }

    /// The command actually applied in the last step, after saturation.
    pub fn applied(&self) -> &[f64] {
        &self.applied
    }

    /// The saturation limits (N m or V) per joint.
    pub fn limits(&self) -> &[f64] {
        &self.limits
    }

    /// Puts the arm at `(q, qd)` and the clock at zero.
    pub fn reset(&mut self, q: &[f64], qd: &[f64]) -> Result<()> {
        let n = self.dof();
        check("q", q, n)?;
        check("qd", qd, n)?;
        self.q.copy_from_slice(q);
        self.qd.copy_from_slice(qd);
        self.qdd.fill(0.0);
        self.applied.fill(0.0);
        self.t = 0.0;
        self.steps = 0;
        Ok(())
    }

    /// Attaches a rigid payload at the tool (in the tool frame) of the true plant; the
    /// state is kept. Replaces any payload attached before.
    pub fn attach_payload(&mut self, payload: &Inertial) -> Result<()> {
        let loaded = self.unloaded.with_payload(payload)?;
        self.fd_model = loaded.without_friction();
        self.model = loaded;
        Ok(())
    }

    /// Removes the payload; the state is kept.
    pub fn detach_payload(&mut self) {
        self.model = self.unloaded.clone();
        self.fd_model = self.model.without_friction();
    }

    /// Advances one control period with `command` (torques or voltages) held constant.
    /// Never allocates.
    ///
    /// Errors on a command of the wrong length or with a non-finite entry (naming
    /// `command[i]`). A step that would make the state non-finite (the integrator
    /// diverged, or a command or state so large that the dynamics overflowed) is
    /// [`SimError::Diverged`] naming the quantity (`q`, `qd`, `qdd` or `tau`), the joint
    /// and the value; the plant then keeps its state, time and last applied command from
    /// before the step, so it is never left with a non-finite state. A failing step for
    /// another reason (a mass matrix that is not positive definite) is rolled back too.
    pub fn step(&mut self, command: &[f64]) -> Result<()> {
        let n = self.dof();
        check("command", command, n)?;
        self.saved_q.copy_from_slice(&self.q);
        self.saved_qd.copy_from_slice(&self.qd);
        self.saved_qdd.copy_from_slice(&self.qdd);
        self.saved_applied.copy_from_slice(&self.applied);
        let result = self.integrate(command);
        if result.is_err() {
            self.q.copy_from_slice(&self.saved_q);
            self.qd.copy_from_slice(&self.saved_qd);
            self.qdd.copy_from_slice(&self.saved_qdd);
            self.applied.copy_from_slice(&self.saved_applied);
            return result;
        }
        self.steps += 1;
        self.t = self.steps as f64 * self.config.dt;
        Ok(())
    }

    /// The body of [`Plant::step`]: saturate, integrate, check the new state.
    fn integrate(&mut self, command: &[f64]) -> Result<()> {
        let n = self.dof();
        for i in 0..n {
            let l = self.limits[i];
            self.applied[i] = command[i].clamp(-l, l);
        }
        let h = self.config.dt / self.config.substeps as f64;
        for s in 0..self.config.substeps {
            match self.config.integrator {
                Integrator::Rk4 => self.rk4(h, s == 0)?,
                Integrator::SemiImplicitEuler => self.euler(h, s == 0)?,
            }
        }
        for (state, v) in [("q", &self.q), ("qd", &self.qd), ("qdd", &self.qdd)] {
            if let Some(joint) = v.iter().position(|x| !x.is_finite()) {
                return Err(SimError::Diverged {
                    t: self.t,
                    joint,
                    state,
                    value: v[joint],
                });
            }
        }
        Ok(())
    }

    /// Total mechanical energy: rigid-body and rotor kinetic energy plus potential energy.
    pub fn energy(&mut self) -> Result<f64> {
        let k = kinetic_energy(&self.model, &mut self.ws, &self.q, &self.qd)?;
        let rotor: f64 = self
            .model
            .joints()
            .iter()
            .zip(&self.qd)
            .map(|(j, v)| 0.5 * j.drive.armature() * v * v)
            .sum();
        let p = potential_energy(&self.model, &mut self.ws, &self.q)?;
        Ok(k + rotor + p)
    }

    /// The torque the plant's own inverse dynamics needs for `(q, qd, qdd)` with the
    /// ideal (sign) friction law: for tests and for reference feedforward.
    pub fn inverse_dynamics(
        &mut self,
        q: &[f64],
        qd: &[f64],
        qdd: &[f64],
        tau: &mut [f64],
    ) -> Result<()> {
        inverse_dynamics(&self.model, &mut self.ws, q, qd, qdd, tau)?;
        Ok(())
    }

    /// `qdd = f(q, qd)` with the held command, into `out`.
    fn accel(&mut self, use_tmp: bool, out_stage: usize) -> Result<()> {
        let n = self.dof();
        let (q, qd) = if use_tmp {
            (&self.q_tmp, &self.qd_tmp)
        } else {
            (&self.q, &self.qd)
        };
        for i in 0..n {
            let j = &self.model.joints()[i];
            let coulomb = self.config.coulomb.coulomb(&j.drive, qd[i]);
            self.tau_tmp[i] = match self.config.actuation {
                Actuation::Torque => self.applied[i] - j.drive.joint_viscous() * qd[i] - coulomb,
                Actuation::Voltage => match &j.motor {
                    // (2.29): motor torque after its viscous and back-EMF losses
                    Some(m) => m.joint_torque(&j.drive, self.applied[i], qd[i]) - coulomb,
                    None => 0.0,
                },
            };
        }
        let out = &mut self.k_qd[out_stage];
        let t = self.t;
        forward_dynamics_full(&self.fd_model, &mut self.ws, q, qd, &self.tau_tmp, out).map_err(
            |e| match e {
                // An intermediate state, the joint torque or the acceleration overflowed.
                DynamicsError::NonFinite { name, index, value } => SimError::Diverged {
                    t,
                    joint: index,
                    state: name,
                    value,
                },
                DynamicsError::NonFiniteResult {
                    quantity,
                    index,
                    value,
                    ..
                } => SimError::Diverged {
                    t,
                    joint: index,
                    state: quantity,
                    value,
                },
                other => SimError::Dynamics(other),
            },
        )?;
        Ok(())
    }

    fn rk4(&mut self, h: f64, first: bool) -> Result<()> {
        let n = self.dof();
        // stage 1
        self.accel(false, 0)?;
        if first {
            self.qdd.copy_from_slice(&self.k_qd[0]);
        }
        self.k_q[0].copy_from_slice(&self.qd);
        for (stage, c) in [(1usize, 0.5), (2, 0.5), (3, 1.0)] {
            for i in 0..n {
                self.q_tmp[i] = self.q[i] + c * h * self.k_q[stage - 1][i];
                self.qd_tmp[i] = self.qd[i] + c * h * self.k_qd[stage - 1][i];
            }
            self.k_q[stage].copy_from_slice(&self.qd_tmp);
            self.accel(true, stage)?;
        }
        for i in 0..n {
            self.q[i] += h / 6.0
                * (self.k_q[0][i] + 2.0 * self.k_q[1][i] + 2.0 * self.k_q[2][i] + self.k_q[3][i]);
            self.qd[i] += h / 6.0
                * (self.k_qd[0][i]
                    + 2.0 * self.k_qd[1][i]
                    + 2.0 * self.k_qd[2][i]
                    + self.k_qd[3][i]);
        }
        Ok(())
    }

    fn euler(&mut self, h: f64, first: bool) -> Result<()> {
        self.accel(false, 0)?;
        if first {
            self.qdd.copy_from_slice(&self.k_qd[0]);
        }
        for i in 0..self.dof() {
            self.qd[i] += h * self.k_qd[0][i];
            self.q[i] += h * self.qd[i];
        }
        Ok(())
    }
}

fn check(name: &'static str, v: &[f64], n: usize) -> Result<()> {
    if v.len() != n {
        return Err(invalid(
            name,
            format!("has length {}, expected {n}", v.len()),
        ));
    }
    if let Some(i) = v.iter().position(|x| !x.is_finite()) {
        return Err(invalid(
            format!("{name}[{i}]"),
            format!("is not finite ({})", v[i]),
        ));
    }
    Ok(())
}
