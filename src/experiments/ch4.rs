//! Chapter 4 of the thesis (Simulations I-IV, Tables 4.1-4.4): PD, computed torque (CT),
//! adaptive computed torque (ACT) and LWPR-learned feedforward on the PUMA 560.
//!
//! Protocol, the same for every table: the *true plant* differs from what the
//! controllers know (payload, parameter error, friction); PD and CT are evaluated on a
//! fresh run after one settling cycle; ACT adapts for the stated time and is then
//! evaluated with adaptation off; LWPR learns online in its own feedforward controller
//! (`u = K_p e + K_d e' + f(q_d, qd_d, qdd_d)`, updates at 200 Hz from the measured
//! state and applied torque) and is evaluated with learning off. Errors are RMS over
//! one cycle of the tool position (mm) and orientation (deg). Timing of learning runs
//! on the deterministic cost-model clock, so results repeat bit for bit.
//!
//! The summary's `signals` (see the module `experiments`) hold one evaluated cycle per
//! row, on the time axis of the trajectory's phase (`time` 0 is its first sample):
//! `joints/desired`, `path/desired` and, per row label, `joints/<label>` and
//! `path/<label>` (tool position). Which cycle: Simulation I the 0.25 Hz column (Figure
//! 4.1), Simulations II-IV the last condition (+1 kg, +5 %: Figures 4.3, 4.5, 4.6), the
//! generalisation runs the LWPR controller under every condition on the training
//! trajectory (the faster ones have other time axes).
//!
//! With a `[blend]` table (`scale`, per joint, N m), the generalisation table gets a
//! second set of rows, `<condition>, blended`: the same trained LWPR, evaluated with
//! its output blended with the nominal rigid-body model by its own confidence
//! (`invdyn_controller::blend`), so that where LWPR knows nothing the model-based
//! feedforward takes over instead of feedback alone. The rows without blending are
//! those of the thesis' controller and do not change.

use std::time::Instant;

use invdyn_controller::{
    Adaptive, AdaptiveConfig, AdaptiveFriction, Blend, Controller, ControllerConfig, CostClock,
    Costs, Gains, Law, LwprModel, Output, RbdModel, Schedule, TickReport,
};
use invdyn_dynamics::ik::{IkOptions, IkTarget, inverse_kinematics};
use invdyn_dynamics::{Inertial, Model, Workspace, forward_kinematics};
use invdyn_lwpr::{Lwpr, LwprConfig};
use invdyn_sim::trajectory::{
    Babbling, Figure8, Figure8Shape, IkConversion, JointTrajectory, PeForm, PersistentExcitation,
    WristOscillation, to_joint_space,
};
use invdyn_sim::{CoulombModel, Plant, PlantConfig, SensorConfig, Sensors};
use nalgebra::{Unit, Vector3};
use serde::{Deserialize, Serialize};
use serde_json::json;

use super::closed_loop::{Errors, Loop};
use super::cycles::{CycleTrace, trace_signals};
use super::limits::DT;
use super::setup::{resolve_lwpr_norm, torque_gains};
use super::{ExperimentError, Outcome, Row, RunOptions, Table, limits};

/// The TOML definition of a chapter-4 experiment.
///
/// Validated whole before anything is simulated: rates in `(0, MAX_RATE_HZ]`, durations
/// finite and positive, every cycle at most [`limits::MAX_TRAJECTORY_S`] and the whole
/// run at most [`limits::MAX_SIMULATED_TICKS`] ticks (see [`super::limits`]).
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Ch4Config {
    /// Experiment name.
    pub name: String,
    /// Which table: `sim1` .. `sim4`.
    pub table: String,
    /// Robot (shipped name or path).
    pub robot: String,
    /// `--quick` divides every duration by this.
    pub quick_divisor: f64,
    /// Trajectory settings.
    pub trajectory: TrajectoryConfig,
    /// Controller settings.
    pub control: ControlConfig,
    /// Durations, s.
    pub durations: Durations,
    /// What the true plant has that the controllers do not know.
    #[serde(default)]
    pub perturbation: Perturbation,
    /// LWPR parameters (the reference library's names).
    pub lwpr: toml::Value,
    /// Motor babbling (Simulation IV).
    #[serde(default)]
    pub babbling: Option<BabblingConfig>,
    /// Confidence blend of the generalisation table's extra rows (`scale`: per joint,
    /// the LWPR uncertainty in N m at which LWPR and the nominal model weigh equally);
    /// none: no blended rows.
    #[serde(default)]
    pub blend: Option<Blend>,
}

/// Trajectory settings.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TrajectoryConfig {
    /// `figure8` (4.1) or `pe` (4.2).
    pub kind: String,
    /// Figure-8 start point in the model's base frame, m.
    #[serde(default)]
    pub start: [f64; 3],
    /// Figure-8 width and length, m.
    #[serde(default)]
    pub width: f64,
    /// Figure-8 length, m.
    #[serde(default)]
    pub length: f64,
    /// `K_c` values (rad/s), one per table column pair.
    #[serde(default)]
    pub k_c: Vec<f64>,
    /// Amplitude of the sinusoidal wrist orientation, deg.
    #[serde(default)]
    pub wrist_amplitude_deg: f64,
    /// Figure-8: `as-printed` (default, eq. 4.1 as printed: a parabolic arch) or
    /// `lissajous` (the eight the thesis' figures draw).
    #[serde(default)]
    pub shape: Figure8Shape,
    /// Seed configuration of the IK.
    pub ik_seed: Vec<f64>,
    /// Whether IK must respect the joint limits.
    #[serde(default)]
    pub enforce_joint_limits: bool,
    /// PE offsets `a_i`, rad.
    #[serde(default)]
    pub pe_a: Vec<f64>,
    /// PE gains `b_i`, rad.
    #[serde(default)]
    pub pe_b: Vec<f64>,
    /// PE `w_PE`, rad/s.
    #[serde(default)]
    pub pe_w: f64,
    /// PE harmonics (0: eq. 4.2 as printed).
    #[serde(default)]
    pub pe_harmonics: u32,
}

/// Controller settings.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ControlConfig {
    /// Natural frequency of the designed error dynamics, rad/s: CT/ACT acceleration gains
    /// `omega^2, 2 zeta omega`; PD/feedforward torque gains the same times each joint's
    /// inertia `diag(M(q_0))` at the start.
    pub omega: f64,
    /// Damping ratio.
    pub zeta: f64,
    /// Learner update rate, Hz.
    pub update_hz: f64,
    /// ACT: ticks between parameter updates.
    pub act_update_every: u32,
    /// ACT gain.
    pub act_gamma: f64,
    /// Torque limits, N m.
    pub torque_limit: f64,
}

/// Durations, s.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Durations {
    /// LWPR training milestones on the first condition (e.g. `[60, 180]`).
    #[serde(default)]
    pub train: Vec<f64>,
    /// Further training / adaptation time under each condition.
    #[serde(default)]
    pub extra: f64,
    /// ACT adaptation time.
    #[serde(default)]
    pub act: f64,
    /// LWPR training after motor babbling (Simulation IV).
    #[serde(default)]
    pub after_babbling: f64,
}

/// Plant perturbations.
#[derive(Debug, Clone, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Perturbation {
    /// Payloads at the tool, kg (one table column pair each).
    #[serde(default)]
    pub payloads_kg: Vec<f64>,
    /// Relative errors of every mass, COM and inertia (one column pair each).
    #[serde(default)]
    pub param_errors: Vec<f64>,
    /// Viscous and Coulomb friction in the plant.
    #[serde(default)]
    pub friction: bool,
}

/// Motor babbling settings.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BabblingConfig {
    /// Region, lower corner.
    pub lower: Vec<f64>,
    /// Region, upper corner.
    pub upper: Vec<f64>,
    /// Points visited.
    pub points: usize,
    /// Move time, s.
    pub move_time: f64,
    /// Dwell time, s.
    pub dwell_time: f64,
    /// Sinusoid amplitude, rad.
    pub amplitude: f64,
    /// Sinusoid frequency, Hz.
    pub frequency: f64,
}

struct Ctx {
    cfg: Ch4Config,
    nominal: Model,
    scale: f64,
    seed: u64,
    gains_pd: Gains,
    gains_ct: Gains,
    lwpr_cfg: LwprConfig,
    last_ticks: Option<(TickReport, TickReport)>,
    ticks_total: u64,
    progress: Option<indicatif::ProgressBar>,
    log: Option<EvalLog>,
    /// The trace of the last evaluation.
    trace: Option<CycleTrace>,
    /// The traces kept for the summary's `signals`, by row label.
    kept: Vec<(String, CycleTrace)>,
}

/// The MCAP log of every evaluation of a run (`--out`): `/desired` and `/measured` joint
/// positions, `/command` torques, on one running time axis.
struct EvalLog {
    log: invdyn_sim::McapLog<std::io::BufWriter<std::fs::File>>,
    desired: invdyn_sim::Channel,
    measured: invdyn_sim::Channel,
    command: invdyn_sim::Channel,
    t: f64,
}

fn cfg_err(e: impl std::fmt::Display) -> ExperimentError {
    ExperimentError::Config(e.to_string())
}

impl Ctx {
    fn secs(&self, s: f64) -> usize {
        ((s / self.scale) / DT).round().max(1.0) as usize
    }

    /// The true plant for a condition.
    fn plant_model(&self, payload: f64, error: f64) -> Result<Model, ExperimentError> {
        plant_model(
            &self.nominal,
            self.cfg.perturbation.friction,
            payload,
            error,
        )
    }

    /// What the model-based controllers know: the nominal model, with friction if the
    /// plant has friction.
    fn controller_model(&self) -> Model {
        if self.cfg.perturbation.friction {
            self.nominal.clone()
        } else {
            self.nominal.without_friction()
        }
    }

    fn config(&self, gains: &Gains, learn: bool) -> ControllerConfig {
        let n = self.nominal.dof();
        ControllerConfig {
            period_s: DT,
            gains: gains.clone(),
            fallback_gains: Some(self.gains_pd.clone()),
            limits: vec![self.cfg.control.torque_limit; n],
            max_model_output: None,
            schedule: Schedule {
                update_hz: Some(self.cfg.control.update_hz),
                learn,
                envelope: Some(super::setup::training_envelope(&self.nominal)),
                ..Schedule::default()
            },
        }
    }

    fn controller(&self, gains: &Gains, law: Law) -> Result<Controller, ExperimentError> {
        Controller::new(
            self.config(gains, true),
            law,
            None,
            Box::new(CostClock::new(Costs::default())),
        )
        .map_err(ExperimentError::control)
    }

    /// As [`Ctx::controller`], with the learner's output blended with the nominal model
    /// (what CT knows) by the learner's confidence.
    fn blended_controller(
        &self,
        gains: &Gains,
        law: Law,
        blend: &Blend,
    ) -> Result<Controller, ExperimentError> {
        let mut config = self.config(gains, true);
        config.schedule.blend = Some(blend.clone());
        let prior = RbdModel::new(self.controller_model(), Output::Torque)
            .map_err(ExperimentError::control)?;
        Controller::new(
            config,
            law,
            Some(Box::new(prior)),
            Box::new(CostClock::new(Costs::default())),
        )
        .map_err(ExperimentError::control)
    }

    fn new_loop<'a>(
        &self,
        plant_model: &'a Model,
        ctl: Controller,
        traj: &JointTrajectory,
    ) -> Result<Loop<'a>, ExperimentError> {
        let cfg = PlantConfig {
            coulomb: if self.cfg.perturbation.friction {
                CoulombModel::default()
            } else {
                CoulombModel::Off
            },
            ..PlantConfig::default()
        };
        let mut plant = Plant::new(plant_model.clone(), cfg).map_err(ExperimentError::sim)?;
        let (q, qd, _) = traj.sample(0);
        plant.reset(q, qd).map_err(ExperimentError::sim)?;
        let sensors =
            Sensors::new(plant_model, DT, SensorConfig::default()).map_err(ExperimentError::sim)?;
        Ok(Loop::new(plant, sensors, ctl, plant_model))
    }

    /// Advances the progress display.
    fn step_progress(&self, what: &str, ticks: usize) {
        if let Some(p) = &self.progress {
            p.set_message(what.to_string());
            p.inc(ticks as u64);
        }
    }

    /// Evaluates one cycle of `traj` after `settle` cycles (learning off).
    fn evaluate(
        &mut self,
        lp: &mut Loop<'_>,
        traj: &JointTrajectory,
        settle: usize,
    ) -> Result<Errors, ExperimentError> {
        lp.controller.set_learning(false);
        let len = traj.len();
        let start = (lp.ticks as usize) % len;
        if settle > 0 {
            lp.run(traj, start, settle * len, false, |_, _, _, _| {})?;
        }
        let start = (lp.ticks as usize) % len;
        let mut log_err = None;
        let log = &mut self.log;
        // The signals' trace: the state the controller acted on (as the errors use).
        let kin = lp.kinematics;
        let mut trace = CycleTrace::new(len, kin.dof());
        let mut ws = Workspace::new(kin);
        let mut before = lp.plant.q().to_vec();
        let mut fk_err = None;
        let mut k = 0;
        let e = lp.run(traj, start, len, true, |_, q_des, q, u| {
            if let Some(slot) = trace.slot(start + k) {
                trace.set_joints(slot, q_des, &before);
                let want = forward_kinematics(kin, &mut ws, q_des).map(|p| p.translation.vector);
                let got = forward_kinematics(kin, &mut ws, &before).map(|p| p.translation.vector);
                match (want, got) {
                    (Ok(w), Ok(g)) => trace.set_path(slot, &w, &g),
                    (Err(e), _) | (_, Err(e)) => fk_err = Some(e),
                }
            }
            before.copy_from_slice(q);
            k += 1;
            if let Some(l) = log.as_mut() {
                l.t += DT;
                let t = l.t;
                let r = l
                    .log
                    .write(l.desired, t, &[q_des])
                    .and_then(|()| l.log.write(l.measured, t, &[q]))
                    .and_then(|()| l.log.write(l.command, t, &[u]));
                if let Err(e) = r {
                    log_err = Some(e);
                }
            }
        })?;
        if let Some(e) = log_err {
            return Err(ExperimentError::sim(e));
        }
        if let Some(e) = fk_err {
            return Err(ExperimentError::dynamics(e));
        }
        self.trace = Some(trace);
        self.ticks_total += ((settle + 1) * len) as u64;
        self.step_progress("evaluating", (settle + 1) * len);
        Ok(e)
    }

    /// Keeps the last evaluation's trace for the summary's `signals` as row `label`.
    fn keep(&mut self, label: impl Into<String>) {
        if let Some(t) = self.trace.take() {
            self.kept.push((label.into(), t));
        }
    }

    fn train(
        &mut self,
        lp: &mut Loop<'_>,
        traj: &JointTrajectory,
        seconds: f64,
    ) -> Result<(), ExperimentError> {
        lp.controller.set_learning(true);
        let start = (lp.ticks as usize) % traj.len();
        let n = self.secs(seconds);
        lp.run(traj, start, n, false, |_, _, _, _| {})?;
        self.ticks_total += n as u64;
        self.step_progress("training", n);
        self.last_ticks = Some((lp.controller.report(), lp.controller.wall_report()));
        Ok(())
    }

    /// An untrained LWPR for the task `traj` (which resolves `norm_in = "std"`).
    fn fresh_lwpr(&self, traj: &JointTrajectory) -> Result<Box<LwprModel>, ExperimentError> {
        let n = self.nominal.dof();
        let mut cfg = self.lwpr_cfg.clone();
        resolve_lwpr_norm(&mut cfg, traj)?;
        Ok(Box::new(LwprModel::new(
            Lwpr::new(cfg, 3 * n, n).map_err(ExperimentError::learner)?,
        )))
    }

    fn pd(&mut self, plant: &Model, traj: &JointTrajectory) -> Result<Errors, ExperimentError> {
        let g = self.gains_pd.clone();
        let ctl = self.controller(&g, Law::Pd)?;
        let mut lp = self.new_loop(plant, ctl, traj)?;
        self.evaluate(&mut lp, traj, 1)
    }

    fn ct(&mut self, plant: &Model, traj: &JointTrajectory) -> Result<Errors, ExperimentError> {
        let g = self.gains_ct.clone();
        let law = Law::ComputedTorque(Box::new(
            RbdModel::new(self.controller_model(), Output::Torque)
                .map_err(ExperimentError::control)?,
        ));
        let ctl = self.controller(&g, law)?;
        let mut lp = self.new_loop(plant, ctl, traj)?;
        self.evaluate(&mut lp, traj, 1)
    }

    fn act(
        &mut self,
        plant: &Model,
        traj: &JointTrajectory,
        friction: AdaptiveFriction,
    ) -> Result<Errors, ExperimentError> {
        let g = self.gains_ct.clone();
        let acfg = AdaptiveConfig {
            gamma: self.cfg.control.act_gamma,
            update_every: self.cfg.control.act_update_every,
            friction,
            ..AdaptiveConfig::default()
        };
        let a = Adaptive::new(self.controller_model(), acfg).map_err(ExperimentError::control)?;
        let ctl = self.controller(&g, Law::Adaptive(Box::new(a)))?;
        let mut lp = self.new_loop(plant, ctl, traj)?;
        let act_s = self.cfg.durations.act;
        self.train(&mut lp, traj, act_s)?;
        self.evaluate(&mut lp, traj, 0)
    }
}

/// The true plant for a condition: the nominal model (without friction unless
/// `friction`), `error` on every inertial parameter, `payload` kg at the tool.
fn plant_model(
    nominal: &Model,
    friction: bool,
    payload: f64,
    error: f64,
) -> Result<Model, ExperimentError> {
    let mut m = nominal.clone();
    if !friction {
        m = m.without_friction();
    }
    m = m
        .with_parameter_error(error, invdyn_dynamics::ParameterError::INERTIAL)
        .map_err(ExperimentError::dynamics)?;
    if payload != 0.0 {
        m = m
            .with_point_payload(payload, Vector3::zeros())
            .map_err(ExperimentError::dynamics)?;
    }
    Ok(m)
}

/// Samples of one figure-8 cycle at `k_c` (as [`figure8`] rounds it), checked against
/// the trajectory limits.
fn figure8_len(key: &str, k_c: f64) -> Result<u64, ExperimentError> {
    limits::positive(key, k_c)?;
    limits::trajectory(key, ((std::f64::consts::TAU / k_c) / DT).round() * DT)
}

impl Ch4Config {
    /// Checks the whole definition against the robot (`n` joints) before anything is
    /// simulated: every key's type, range and finiteness, what the table needs, the
    /// learner configuration, every plant of the conditions, and the total simulated
    /// ticks (with `scale`, the `--quick` divisor or 1) against
    /// [`limits::MAX_SIMULATED_TICKS`]. Returns the ticks the run will simulate.
    fn validate(&self, nominal: &Model, scale: f64) -> Result<u64, ExperimentError> {
        use limits::{all_finite, bad, finite, non_negative, positive, rate, ticks};
        let n = nominal.dof();
        let table = self.table.as_str();
        if !matches!(table, "sim1" | "sim2" | "sim3" | "sim4" | "generalisation") {
            return Err(bad(format!(
                "table `{table}` is not one of sim1..sim4, generalisation"
            )));
        }
        limits::quick_divisor(self.quick_divisor)?;
        let t = &self.trajectory;
        let want_kind = if table == "sim4" { "pe" } else { "figure8" };
        if t.kind != want_kind {
            return Err(bad(format!(
                "trajectory.kind is `{}`; table `{table}` runs on `{want_kind}`",
                t.kind
            )));
        }
        if t.ik_seed.len() != n {
            return Err(bad(format!(
                "`trajectory.ik_seed` has {} values, {} has {n} joints",
                t.ik_seed.len(),
                self.robot
            )));
        }
        all_finite("trajectory.ik_seed", &t.ik_seed)?;
        // The cycle of every trajectory the table runs.
        let mut cycles: Vec<u64> = Vec::new();
        if table == "sim4" {
            for (key, v) in [("trajectory.pe_a", &t.pe_a), ("trajectory.pe_b", &t.pe_b)] {
                if v.len() != n {
                    return Err(bad(format!("`{key}` has {} values, expected {n}", v.len())));
                }
                all_finite(key, v)?;
            }
            positive("trajectory.pe_w", t.pe_w)?;
            if t.pe_harmonics > limits::MAX_PE_HARMONICS {
                return Err(bad(format!(
                    "`trajectory.pe_harmonics` = {} is more than MAX_PE_HARMONICS = {}",
                    t.pe_harmonics,
                    limits::MAX_PE_HARMONICS
                )));
            }
            cycles.push(limits::trajectory(
                "trajectory.pe_w",
                ((std::f64::consts::TAU / t.pe_w) / DT).round() * DT,
            )?);
        } else {
            all_finite("trajectory.start", &t.start)?;
            positive("trajectory.width", t.width)?;
            positive("trajectory.length", t.length)?;
            finite("trajectory.wrist_amplitude_deg", t.wrist_amplitude_deg)?;
            let need = if table == "sim1" {
                "two values"
            } else {
                "at least one value"
            };
            if (table == "sim1" && t.k_c.len() != 2) || t.k_c.is_empty() {
                return Err(bad(format!(
                    "`trajectory.k_c` needs {need} for table `{table}`, got {}",
                    t.k_c.len()
                )));
            }
            for (i, k) in t.k_c.iter().enumerate() {
                cycles.push(figure8_len(&format!("trajectory.k_c[{i}]"), *k)?);
            }
        }
        let c = &self.control;
        positive("control.omega", c.omega)?;
        positive("control.zeta", c.zeta)?;
        rate("control.update_hz", c.update_hz)?;
        if c.act_update_every == 0 {
            return Err(bad("`control.act_update_every` must be at least 1"));
        }
        positive("control.act_gamma", c.act_gamma)?;
        positive("control.torque_limit", c.torque_limit)?;
        let d = &self.durations;
        for (i, v) in d.train.iter().enumerate() {
            positive(&format!("durations.train[{i}]"), *v)?;
        }
        non_negative("durations.extra", d.extra)?;
        non_negative("durations.act", d.act)?;
        non_negative("durations.after_babbling", d.after_babbling)?;
        let p = &self.perturbation;
        for (i, v) in p.payloads_kg.iter().enumerate() {
            non_negative(&format!("perturbation.payloads_kg[{i}]"), *v)?;
        }
        for (i, v) in p.param_errors.iter().enumerate() {
            let key = format!("perturbation.param_errors[{i}]");
            if finite(&key, *v)? <= -1.0 {
                return Err(bad(format!("`{key}` must be above -1, got {v}")));
            }
        }
        // What each table uses, and the plants of its conditions.
        let conditions: Vec<(f64, f64)> = match table {
            "sim2" => p.payloads_kg.iter().map(|m| (*m, 0.0)).collect(),
            "sim3" | "sim4" => p.param_errors.iter().map(|e| (0.0, *e)).collect(),
            "generalisation" => p
                .payloads_kg
                .iter()
                .map(|m| (*m, 0.0))
                .chain(p.param_errors.iter().map(|e| (0.0, *e)))
                .collect(),
            _ => Vec::new(),
        };
        if matches!(table, "sim2" | "sim3" | "sim4") && conditions.len() != 2 {
            return Err(bad(format!(
                "table `{table}` needs two conditions (perturbation.{}), got {}",
                if table == "sim2" {
                    "payloads_kg"
                } else {
                    "param_errors"
                },
                conditions.len()
            )));
        }
        for &(payload, error) in conditions.iter().chain([(0.0, 0.0)].iter()) {
            plant_model(nominal, p.friction, payload, error)?;
        }
        super::setup::check_lwpr("lwpr", &self.lwpr_config()?, 3 * n, n)?;
        if let Some(bl) = &self.blend {
            if bl.scale.len() != n {
                return Err(bad(format!(
                    "`blend.scale` has {} values, {} has {n} joints",
                    bl.scale.len(),
                    self.robot
                )));
            }
            for (i, v) in bl.scale.iter().enumerate() {
                positive(&format!("blend.scale[{i}]"), *v)?;
            }
        }
        // The budget of simulated ticks, stage by stage as the tables run them.
        let mut b = limits::Budget::default();
        let tk = |key: &str, s: f64| ticks(key, s, scale);
        // `secs(0)` is one tick.
        let tk0 = |key: &str, s: f64| {
            if s == 0.0 {
                Ok(1)
            } else {
                ticks(key, s, scale)
            }
        };
        match table {
            "sim1" => {
                let (ls, lf) = (cycles[0], cycles[1]);
                if d.train.len() != 2 || d.train[1] <= d.train[0] {
                    return Err(bad(format!(
                        "`durations.train` needs two increasing milestones, got {:?}",
                        d.train
                    )));
                }
                positive("durations.extra", d.extra)?;
                b.add("PD and CT", 4, ls + lf)?;
                b.add("LWPR evaluations", 1, 3 * ls + 2 * lf)?;
                b.add(
                    "durations.train[0]",
                    1,
                    tk("durations.train[0]", d.train[0])?,
                )?;
                b.add(
                    "durations.train[1]",
                    1,
                    tk("durations.train[1]", d.train[1] - d.train[0])?,
                )?;
                b.add("durations.extra", 1, tk("durations.extra", d.extra)?)?;
            }
            "sim2" | "sim3" => {
                let l = cycles[0];
                positive("durations.extra", d.extra)?;
                positive("durations.act", d.act)?;
                let pre = tk0("durations.train", d.train.last().copied().unwrap_or(0.0))?;
                let per = [
                    5 * l,
                    tk("durations.act", d.act)?,
                    l,
                    pre,
                    tk("durations.extra", d.extra)?,
                ];
                for (what, v) in [
                    "PD, CT, ACT",
                    "durations.act",
                    "LWPR",
                    "durations.train",
                    "durations.extra",
                ]
                .into_iter()
                .zip(per)
                {
                    b.add(what, 2, v)?;
                }
            }
            "sim4" => {
                let l = cycles[0];
                positive("durations.act", d.act)?;
                positive("durations.after_babbling", d.after_babbling)?;
                let bab = self
                    .babbling
                    .as_ref()
                    .ok_or_else(|| bad("table `sim4` needs a [babbling] table"))?;
                for (key, v) in [
                    ("babbling.lower", &bab.lower),
                    ("babbling.upper", &bab.upper),
                ] {
                    if v.len() != n {
                        return Err(bad(format!("`{key}` has {} values, expected {n}", v.len())));
                    }
                    all_finite(key, v)?;
                }
                if let Some(i) = (0..n).find(|&i| bab.lower[i] > bab.upper[i]) {
                    return Err(bad(format!(
                        "`babbling.lower[{i}]` = {} is above `babbling.upper[{i}]` = {}",
                        bab.lower[i], bab.upper[i]
                    )));
                }
                if bab.points == 0 {
                    return Err(bad("`babbling.points` must be at least 1"));
                }
                positive("babbling.move_time", bab.move_time)?;
                positive("babbling.dwell_time", bab.dwell_time)?;
                non_negative("babbling.amplitude", bab.amplitude)?;
                positive("babbling.frequency", bab.frequency)?;
                let points = ((bab.points as f64 / scale).ceil()).max(1.0);
                let bl = limits::trajectory(
                    "babbling.points",
                    points * (bab.move_time + bab.dwell_time),
                )? + 1;
                let train = d.train.first().copied().unwrap_or(240.0);
                let per = [
                    6 * l,
                    2 * tk("durations.act", d.act)?,
                    tk("durations.train", train)?,
                    bl,
                    tk("durations.after_babbling", d.after_babbling)?,
                ];
                for (what, v) in [
                    "PD, CT, ACT, LWPR",
                    "durations.act",
                    "durations.train",
                    "babbling",
                    "durations.after_babbling",
                ]
                .into_iter()
                .zip(per)
                {
                    b.add(what, 2, v)?;
                }
            }
            _ => {
                let pre = d.train.last().copied().unwrap_or(180.0);
                b.add("durations.train", 1, tk("durations.train", pre)?)?;
                for l in &cycles {
                    b.add("a speed", 5, *l)?;
                }
                b.add(
                    "a payload or parameter error",
                    5 * conditions.len() as u64,
                    cycles[0],
                )?;
                if self.blend.is_some() {
                    // The blended evaluations: one settling and one evaluated cycle.
                    for l in &cycles {
                        b.add("a blended speed", 2, *l)?;
                    }
                    b.add(
                        "a blended payload or parameter error",
                        2 * conditions.len() as u64,
                        cycles[0],
                    )?;
                }
            }
        }
        Ok(b.total())
    }

    /// The `[lwpr]` table as an LWPR configuration.
    fn lwpr_config(&self) -> Result<LwprConfig, ExperimentError> {
        LwprConfig::from_toml_str(&toml::to_string(&self.lwpr).map_err(cfg_err)?)
            .map_err(|e| ExperimentError::Config(format!("lwpr: {e}")))
    }
}

fn pair(e: &Errors) -> [Option<f64>; 2] {
    [Some(e.rms_mm()), Some(e.rms_deg())]
}

/// One period of the figure-8 at `k_c`, rounded to whole control periods.
fn figure8(ctx: &Ctx, k_c: f64) -> Result<(JointTrajectory, f64), ExperimentError> {
    let t = &ctx.cfg.trajectory;
    let period = ((2.0 * std::f64::consts::PI / k_c) / DT).round() * DT;
    let k = 2.0 * std::f64::consts::PI / period;
    let mut ws = Workspace::new(&ctx.nominal);
    let opts = IkOptions {
        respect_limits: t.enforce_joint_limits,
        ..IkOptions::default()
    };
    let mut q0 = vec![0.0; ctx.nominal.dof()];
    inverse_kinematics(
        &ctx.nominal,
        &mut ws,
        &IkTarget::Position(Vector3::from(t.start)),
        &t.ik_seed,
        &opts,
        &mut q0,
    )
    .map_err(|e| ExperimentError::Config(format!("trajectory.start is not reachable: {e}")))?;
    let base = forward_kinematics(&ctx.nominal, &mut ws, &q0)
        .map_err(ExperimentError::dynamics)?
        .rotation;
    let mut path = Figure8 {
        width: t.width,
        length: t.length,
        start: Vector3::from(t.start),
        angular_frequency: k,
        orientation: None,
        shape: t.shape,
    };
    if t.wrist_amplitude_deg != 0.0 {
        path = path.with_orientation(WristOscillation {
            base,
            axis: Unit::new_normalize(Vector3::z()),
            amplitude: t.wrist_amplitude_deg.to_radians(),
            angular_frequency: k,
        });
    }
    let conv = IkConversion {
        ik: IkOptions {
            respect_limits: t.enforce_joint_limits,
            position_tolerance: 1e-10,
            orientation_tolerance: 1e-10,
            ..IkOptions::default()
        },
        check_limits: t.enforce_joint_limits,
        ..IkConversion::default()
    };
    let traj = to_joint_space(&ctx.nominal, &path, &q0, &conv).map_err(ExperimentError::sim)?;
    Ok((traj, k))
}

fn pe(ctx: &Ctx) -> Result<JointTrajectory, ExperimentError> {
    let t = &ctx.cfg.trajectory;
    let form = if t.pe_harmonics == 0 {
        PeForm::AsPrinted
    } else {
        PeForm::Harmonics {
            terms: t.pe_harmonics,
        }
    };
    let pe = PersistentExcitation {
        a: t.pe_a.clone(),
        b: t.pe_b.clone(),
        w: t.pe_w,
        form,
    };
    let period = (pe.period() / DT).round() * DT;
    let pe = PersistentExcitation {
        w: 2.0 * std::f64::consts::PI / period,
        ..pe
    };
    pe.tabulate(DT, period).map_err(ExperimentError::sim)
}

/// Parses and validates a chapter-4 definition (see `Ch4Config::validate`): the
/// definition, its robot and the `--quick` divisor in force.
fn prepare(text: &str, opts: &RunOptions) -> Result<(Ch4Config, Model, f64), ExperimentError> {
    let cfg: Ch4Config = toml::from_str(text).map_err(cfg_err)?;
    let nominal = Model::load(&cfg.robot).map_err(ExperimentError::dynamics)?;
    limits::quick_divisor(cfg.quick_divisor)?;
    let scale = if opts.quick { cfg.quick_divisor } else { 1.0 };
    cfg.validate(&nominal, scale)?;
    Ok((cfg, nominal, scale))
}

/// Checks a chapter-4 definition whole, as [`run`] does before simulating anything.
pub fn check(text: &str, opts: &RunOptions) -> Result<(), ExperimentError> {
    prepare(text, opts).map(drop)
}

/// Runs a chapter-4 experiment from its TOML text.
pub fn run(text: &str, opts: &RunOptions) -> Result<Outcome, ExperimentError> {
    let wall = Instant::now();
    let (cfg, nominal, scale) = prepare(text, opts)?;
    let n = nominal.dof();
    let lwpr_cfg = cfg.lwpr_config()?;
    // Gains: CT/ACT acceleration gains; PD/FF torque gains scaled by each joint's inertia.
    let c = &cfg.control;
    let gains_ct = Gains::from_natural_frequency(n, c.omega, c.zeta);
    let gains_pd = torque_gains(&nominal, &cfg.trajectory.ik_seed, c.omega, c.zeta)?;
    let progress = opts.progress.then(|| {
        let p = indicatif::ProgressBar::new_spinner();
        p.set_style(
            indicatif::ProgressStyle::with_template("{spinner} {msg}: {pos} ticks ({per_sec})")
                .unwrap_or_else(|_| indicatif::ProgressStyle::default_spinner()),
        );
        p
    });
    // The log is written under a temporary name and renamed once the run has succeeded;
    // on any error `log_file` is dropped and removes it.
    let log_file = opts
        .out
        .as_ref()
        .map(|dir| crate::atomic::TempFile::new(&dir.join("run.mcap")));
    let log = match &log_file {
        Some(file) => {
            if let Some(dir) = &opts.out {
                std::fs::create_dir_all(dir).map_err(ExperimentError::io)?;
            }
            let mut log = invdyn_sim::McapLog::create(file.path()).map_err(ExperimentError::sim)?;
            let desired = log
                .add_channel("/desired", &["q"])
                .map_err(ExperimentError::sim)?;
            let measured = log
                .add_channel("/measured", &["q"])
                .map_err(ExperimentError::sim)?;
            let command = log
                .add_channel("/command", &["tau"])
                .map_err(ExperimentError::sim)?;
            Some(EvalLog {
                log,
                desired,
                measured,
                command,
                t: 0.0,
            })
        }
        None => None,
    };
    let mut ctx = Ctx {
        cfg: cfg.clone(),
        nominal,
        scale,
        seed: opts.seed,
        gains_pd,
        gains_ct,
        lwpr_cfg,
        last_ticks: None,
        ticks_total: 0,
        progress,
        log,
        trace: None,
        kept: Vec::new(),
    };
    let mut notes: Vec<String> = vec![format!(
        "LWPR learns online inside its own feedforward controller (PD with the same gains plus the LWPR output, updates at {} Hz from the measured state and applied torque), not under a separate low-gain PD; gains are our choice (error dynamics at {} rad/s), the thesis gives none",
        cfg.control.update_hz, cfg.control.omega
    )];
    let table = match cfg.table.as_str() {
        "sim1" => sim1(&mut ctx, &mut notes)?,
        "sim2" | "sim3" => sim23(&mut ctx, &mut notes)?,
        "sim4" => sim4(&mut ctx, &mut notes)?,
        // `validate` has checked the table's name.
        _ => generalisation(&mut ctx, &mut notes)?,
    };
    if let Some(p) = &ctx.progress {
        p.finish_and_clear();
    }
    let log_path = match (ctx.log.take(), log_file) {
        (Some(l), Some(file)) => {
            l.log.finish().map_err(ExperimentError::sim)?;
            Some(file.commit().map_err(ExperimentError::io)?)
        }
        _ => None,
    };
    if opts.quick {
        notes.push(format!(
            "quick mode: every duration divided by {}",
            cfg.quick_divisor
        ));
    }
    let (ticks, wall_ticks) = ctx.last_ticks.unwrap_or((
        TickReport::new(&Default::default(), &Default::default(), DT, true),
        TickReport::new(&Default::default(), &Default::default(), DT, false),
    ));
    let disagreements = table.disagreements();
    let summary = json!({
        "not_reproduced": disagreements,
        "experiment": cfg.name,
        "seed": opts.seed,
        "quick": opts.quick,
        "settings": serde_json::to_value(&cfg).map_err(cfg_err)?,
        "table": table,
        "ticks": ticks,
        "simulated_ticks": ctx.ticks_total,
        "notes": notes,
        "log": log_path.as_ref().map(|p| p.display().to_string()),
        "signals": trace_signals(&ctx.kept, DT),
        "timing": { "wall_s": wall.elapsed().as_secs_f64(), "ticks": wall_ticks },
    });
    Ok(Outcome {
        table,
        summary,
        log_path,
    })
}

fn sim1(ctx: &mut Ctx, notes: &mut Vec<String>) -> Result<Table, ExperimentError> {
    let k_c = ctx.cfg.trajectory.k_c.clone();
    if k_c.len() != 2 {
        return Err(ExperimentError::Config(
            "trajectory.k_c needs two values".into(),
        ));
    }
    let (slow, k1) = figure8(ctx, k_c[0])?;
    let (fast, k2) = figure8(ctx, k_c[1])?;
    notes.push(format!(
        "K_c rounded to whole-millisecond periods: {:.6} and {:.6} rad/s ({:.4} and {:.4} Hz)",
        k1,
        k2,
        k1 / std::f64::consts::TAU,
        k2 / std::f64::consts::TAU
    ));
    if !ctx.cfg.trajectory.enforce_joint_limits {
        notes.push("the figure-8 from the thesis' start point needs the elbow past its joint limit (q3 < -225 deg); joint limits are not enforced, as in the thesis' MATLAB simulation".into());
    }
    let plant = ctx.plant_model(0.0, 0.0)?;
    // Signals: the 0.25 Hz evaluations (Figure 4.1), labelled by their rows.
    let pd_slow = ctx.pd(&plant, &slow)?;
    ctx.keep("PD");
    let pd = [pd_slow, ctx.pd(&plant, &fast)?];
    let ct_slow = ctx.ct(&plant, &slow)?;
    ctx.keep("CT");
    let ct = [ct_slow, ctx.ct(&plant, &fast)?];
    let train = ctx.cfg.durations.train.clone();
    if train.len() != 2 {
        return Err(ExperimentError::Config(
            "durations.train needs two milestones".into(),
        ));
    }
    let g = ctx.gains_pd.clone();
    let ctl = ctx.controller(&g, Law::Feedforward(ctx.fresh_lwpr(&slow)?))?;
    let mut lp = ctx.new_loop(&plant, ctl, &slow)?;
    let label180 = format!("LWPR, 180s (0.3 Hz: +{}s)", ctx.cfg.durations.extra);
    let initial = ctx.evaluate(&mut lp, &slow, 0)?;
    ctx.keep("LWPR Initial");
    ctx.train(&mut lp, &slow, train[0])?;
    let after60 = ctx.evaluate(&mut lp, &slow, 0)?;
    ctx.keep("LWPR, 60s");
    ctx.train(&mut lp, &slow, train[1] - train[0])?;
    let after180 = ctx.evaluate(&mut lp, &slow, 0)?;
    ctx.keep(label180.clone());
    // Switch to the faster trajectory (both start at the start point).
    lp.ticks = 0;
    let initial_fast = ctx.evaluate(&mut lp, &fast, 0)?;
    let extra = ctx.cfg.durations.extra;
    ctx.train(&mut lp, &fast, extra)?;
    let after_fast = ctx.evaluate(&mut lp, &fast, 0)?;
    let row =
        |label: &str, a: [Option<f64>; 2], b: [Option<f64>; 2], thesis: [Option<f64>; 4]| Row {
            label: label.into(),
            ours: vec![a[0], a[1], b[0], b[1]],
            thesis: thesis.to_vec(),
            sd: Vec::new(),
        };
    let none = [None, None];
    Ok(Table {
        caption: "Table 4.1: Frequency - RMS position error [mm], orientation error [deg]".into(),
        columns: vec![
            "0.25 Hz [mm]".into(),
            "0.25 Hz [deg]".into(),
            "0.3 Hz [mm]".into(),
            "0.3 Hz [deg]".into(),
        ],
        rows: vec![
            row(
                "PD",
                pair(&pd[0]),
                pair(&pd[1]),
                [Some(4.07), Some(0.89), Some(5.54), Some(2.89)],
            ),
            row(
                "CT",
                pair(&ct[0]),
                pair(&ct[1]),
                [Some(1.80), Some(0.15), Some(2.03), Some(0.22)],
            ),
            row(
                "LWPR Initial",
                pair(&initial),
                pair(&initial_fast),
                [Some(3.56), Some(1.67), Some(4.68), Some(2.54)],
            ),
            row(
                "LWPR, 60s",
                pair(&after60),
                none,
                [Some(2.71), Some(1.31), None, None],
            ),
            row(
                &label180,
                pair(&after180),
                pair(&after_fast),
                [Some(1.95), Some(0.25), Some(2.20), Some(0.42)],
            ),
        ],
    })
}

/// PD, CT, ACT and LWPR errors under one condition.
type Condition = (Errors, Errors, Errors, Errors);

fn sim23(ctx: &mut Ctx, notes: &mut Vec<String>) -> Result<Table, ExperimentError> {
    let is2 = ctx.cfg.table == "sim2";
    let conditions: Vec<(f64, f64)> = if is2 {
        ctx.cfg
            .perturbation
            .payloads_kg
            .iter()
            .map(|p| (*p, 0.0))
            .collect()
    } else {
        ctx.cfg
            .perturbation
            .param_errors
            .iter()
            .map(|e| (0.0, *e))
            .collect()
    };
    if conditions.len() != 2 {
        return Err(ExperimentError::Config(
            "two conditions (payloads_kg or param_errors) are needed".into(),
        ));
    }
    let k_c = ctx
        .cfg
        .trajectory
        .k_c
        .first()
        .copied()
        .ok_or_else(|| ExperimentError::Config("trajectory.k_c".into()))?;
    let (traj, _) = figure8(ctx, k_c)?;
    // LWPR is pre-trained on the nominal plant as in Simulation I, then trains under
    // each condition.
    let pretrain = ctx.cfg.durations.train.last().copied().unwrap_or(0.0);
    let nominal_plant = ctx.plant_model(0.0, 0.0)?;
    let g = ctx.gains_pd.clone();
    notes.push(format!(
        "LWPR pre-trained {pretrain} s on the nominal plant, then trained under each condition"
    ));
    let mut cols = Vec::new();
    // Signals: the last condition's evaluations (Figures 4.3 and 4.5).
    let labels = [
        "PD".to_string(),
        "CT".to_string(),
        format!("ACT, {}s", ctx.cfg.durations.act),
        format!("LWPR, +{}s", ctx.cfg.durations.extra),
    ];
    for (ci, &(payload, error)) in conditions.iter().enumerate() {
        let last = ci + 1 == conditions.len();
        let keep = |ctx: &mut Ctx, r: usize| {
            if last {
                ctx.keep(labels[r].clone());
            }
        };
        let plant = ctx.plant_model(payload, error)?;
        let pd = ctx.pd(&plant, &traj)?;
        keep(ctx, 0);
        let ct = ctx.ct(&plant, &traj)?;
        keep(ctx, 1);
        let act = ctx.act(&plant, &traj, AdaptiveFriction::None)?;
        keep(ctx, 2);
        // LWPR: pre-train again (deterministic, identical model), then train under the condition.
        let ctl = ctx.controller(&g, Law::Feedforward(ctx.fresh_lwpr(&traj)?))?;
        let mut lp = ctx.new_loop(&nominal_plant, ctl, &traj)?;
        ctx.train(&mut lp, &traj, pretrain)?;
        lp.plant
            .reset(traj.sample(0).0, traj.sample(0).1)
            .map_err(ExperimentError::sim)?;
        lp.ticks = 0;
        if payload != 0.0 {
            lp.plant
                .attach_payload(&Inertial::point_mass(payload, Vector3::zeros()))
                .map_err(ExperimentError::sim)?;
        }
        let lwpr = if error != 0.0 {
            // a perturbed plant: a new loop on it with the trained controller
            let ctl = std::mem::replace(&mut lp.controller, ctx.controller(&g, Law::Pd)?);
            let mut lp2 = ctx.new_loop(&plant, ctl, &traj)?;
            let extra = ctx.cfg.durations.extra;
            ctx.train(&mut lp2, &traj, extra)?;
            ctx.evaluate(&mut lp2, &traj, 0)?
        } else {
            let extra = ctx.cfg.durations.extra;
            ctx.train(&mut lp, &traj, extra)?;
            ctx.evaluate(&mut lp, &traj, 0)?
        };
        keep(ctx, 3);
        cols.push((pd, ct, act, lwpr));
    }
    let row = |label: String, f: &dyn Fn(&Condition) -> Errors, thesis: [f64; 4]| Row {
        label,
        ours: cols.iter().flat_map(|c| pair(&f(c))).collect(),
        thesis: thesis.iter().map(|v| Some(*v)).collect(),
        sd: Vec::new(),
    };
    let (caption, columns, t) = if is2 {
        (
            "Table 4.2: Payload - RMS position error [mm], orientation error [deg]",
            vec!["+0.5 kg [mm]", "+0.5 kg [deg]", "+1 kg [mm]", "+1 kg [deg]"],
            [
                [7.34, 0.92, 19.07, 3.39],
                [4.95, 0.60, 16.45, 2.15],
                [4.44, 0.44, 2.70, 1.26],
                [4.16, 0.65, 7.01, 1.29],
            ],
        )
    } else {
        (
            "Table 4.3: Parameter Error - RMS position error [mm], orientation error [deg]",
            vec!["+1% [mm]", "+1% [deg]", "+5% [mm]", "+5% [deg]"],
            [
                [4.56, 1.32, 4.56, 1.32],
                [2.15, 0.25, 2.65, 0.30],
                [2.20, 0.12, 2.75, 0.15],
                [1.55, 0.75, 1.66, 0.86],
            ],
        )
    };
    Ok(Table {
        caption: caption.into(),
        columns: columns.into_iter().map(String::from).collect(),
        rows: vec![
            row(labels[0].clone(), &|c| c.0, t[0]),
            row(labels[1].clone(), &|c| c.1, t[1]),
            row(labels[2].clone(), &|c| c.2, t[2]),
            row(labels[3].clone(), &|c| c.3, t[3]),
        ],
    })
}

fn sim4(ctx: &mut Ctx, notes: &mut Vec<String>) -> Result<Table, ExperimentError> {
    let traj = pe(ctx)?;
    let errors = ctx.cfg.perturbation.param_errors.clone();
    if errors.len() != 2 {
        return Err(ExperimentError::Config(
            "perturbation.param_errors needs two values".into(),
        ));
    }
    let g = ctx.gains_pd.clone();
    let train = ctx.cfg.durations.train.first().copied().unwrap_or(240.0);
    let after_babbling = ctx.cfg.durations.after_babbling;
    let bab = ctx
        .cfg
        .babbling
        .clone()
        .ok_or_else(|| ExperimentError::Config("[babbling] is needed".into()))?;
    let d = &ctx.cfg.durations;
    let labels = [
        "PD".to_string(),
        "CT".to_string(),
        format!("ACT, partial friction, {}s", d.act),
        format!("ACT, full friction, {}s", d.act),
        format!("LWPR, {train}s"),
        format!("LWPR, motor babbling, {after_babbling}s"),
        // Ours, beside the thesis' rows: the other half of the friction model.
        format!("ACT, Coulomb friction only (ours), {}s", d.act),
    ];
    // The babbling trajectory (the same for both conditions), tabulated before anything
    // is simulated.
    let n = ctx.nominal.dof();
    let b = Babbling {
        lower: bab.lower.clone(),
        upper: bab.upper.clone(),
        start: traj.sample(0).0.to_vec(),
        points: ((bab.points as f64 / ctx.scale).ceil() as usize).max(1),
        move_time: bab.move_time,
        dwell_time: bab.dwell_time,
        amplitude: vec![bab.amplitude; n],
        frequency: bab.frequency,
        seed: ctx.seed,
    };
    let btraj = b.tabulate(DT).map_err(ExperimentError::sim)?;
    let mut cols = Vec::new();
    // Signals: the last condition's evaluations (Figure 4.6).
    for (ci, &e) in errors.iter().enumerate() {
        let last = ci + 1 == errors.len();
        let keep = |ctx: &mut Ctx, r: usize| {
            if last {
                ctx.keep(labels[r].clone());
            }
        };
        let plant = ctx.plant_model(0.0, e)?;
        let pd = ctx.pd(&plant, &traj)?;
        keep(ctx, 0);
        let ct = ctx.ct(&plant, &traj)?;
        keep(ctx, 1);
        // Thesis 4.4: "only partial knowledge ... (in this case only viscous friction)".
        let act_partial = ctx.act(&plant, &traj, AdaptiveFriction::ViscousOnly)?;
        keep(ctx, 2);
        let act_full = ctx.act(&plant, &traj, AdaptiveFriction::Full)?;
        keep(ctx, 3);
        // LWPR from scratch on the PE trajectory.
        let ctl = ctx.controller(&g, Law::Feedforward(ctx.fresh_lwpr(&traj)?))?;
        let mut lp = ctx.new_loop(&plant, ctl, &traj)?;
        ctx.train(&mut lp, &traj, train)?;
        let lwpr = ctx.evaluate(&mut lp, &traj, 0)?;
        keep(ctx, 4);
        // LWPR initialised by motor babbling under PD tracking, then trained on PE.
        let ctl = ctx.controller(&g, Law::Feedforward(ctx.fresh_lwpr(&traj)?))?;
        let mut lp = ctx.new_loop(&plant, ctl, &btraj)?;
        // PD-tracked babbling: the learner trains from the data while the controller
        // acts; LWPR predicts ~0 at first, so the command is the PD's.
        lp.controller.set_learning(true);
        lp.run(&btraj, 0, btraj.len(), false, |_, _, _, _| {})?;
        let bticks = btraj.len();
        let ctl = std::mem::replace(&mut lp.controller, ctx.controller(&g, Law::Pd)?);
        let mut lp = ctx.new_loop(&plant, ctl, &traj)?;
        ctx.train(&mut lp, &traj, after_babbling)?;
        let lwpr_mb = ctx.evaluate(&mut lp, &traj, 0)?;
        keep(ctx, 5);
        if !notes.iter().any(|n| n.starts_with("motor babbling")) {
            notes.push(format!(
                "motor babbling: {bticks} samples at 1 kHz ({} learner updates at {} Hz)",
                (bticks as f64 * ctx.cfg.control.update_hz * DT) as usize,
                ctx.cfg.control.update_hz
            ));
        }
        let act_coulomb = ctx.act(&plant, &traj, AdaptiveFriction::CoulombOnly)?;
        keep(ctx, 6);
        if ci == 0 {
            notes.push(
                "ACT, partial friction: the adaptive model has viscous friction only, as thesis 4.4 says; on the PUMA 560 with the Robotics Toolbox's friction the Coulomb levels dominate at these speeds, so it tracks far worse than with the full model. The row 'Coulomb friction only (ours)' has the other half of the friction model".into(),
            );
        }
        cols.push([pd, ct, act_partial, act_full, lwpr, lwpr_mb, act_coulomb]);
    }
    let thesis = [
        [4.12, 0.95, 4.12, 0.95],
        [2.45, 0.55, 3.10, 0.80],
        [2.0, 0.40, 2.1, 0.45],
        [1.65, 0.30, 1.70, 0.32],
        [1.75, 0.45, 1.80, 0.50],
        [1.82, 0.50, 1.85, 0.55],
    ];
    Ok(Table {
        caption: "Table 4.4: Parameter Error and Friction - RMS position error [mm], orientation error [deg]".into(),
        columns: vec!["+1% [mm]".into(), "+1% [deg]".into(), "+5% [mm]".into(), "+5% [deg]".into()],
        rows: (0..labels.len())
            .map(|r| Row {
                label: labels[r].clone(),
                ours: cols.iter().flat_map(|c| pair(&c[r])).collect(),
                thesis: thesis
                    .get(r)
                    .map_or(vec![None; 4], |t| t.iter().map(|v| Some(*v)).collect()),
                sd: Vec::new(),
            })
            .collect(),
    })
}

/// Thesis 4.3, as runs: how far LWPR trained on the 0.25 Hz figure-8 generalises in
/// speed, payload and parameter error before it "predicts zero and relies on feedback".
/// For each condition: RMS position error of the LWPR controller and of PD alone (mm),
/// and the share of the needed torque that LWPR's feedforward supplies along the
/// desired path (`100 * |f_LWPR| / |tau_needed|`, RMS over the cycle, %). With a
/// `[blend]` table, rows `<condition>, blended` follow: the same trained LWPR blended
/// with the nominal model by its confidence (its error, PD's, and the share of the
/// needed torque the blended feedforward supplies).
fn generalisation(ctx: &mut Ctx, notes: &mut Vec<String>) -> Result<Table, ExperimentError> {
    let k_c = ctx.cfg.trajectory.k_c.clone();
    let (train_traj, _) = figure8(
        ctx,
        *k_c.first()
            .ok_or_else(|| ExperimentError::Config("trajectory.k_c".into()))?,
    )?;
    let mut conditions: Vec<(String, f64, f64, f64)> = Vec::new();
    for k in &k_c {
        conditions.push((format!("{:.2} Hz", k / std::f64::consts::TAU), *k, 0.0, 0.0));
    }
    for p in &ctx.cfg.perturbation.payloads_kg {
        conditions.push((format!("+{p} kg"), k_c[0], *p, 0.0));
    }
    for e in &ctx.cfg.perturbation.param_errors {
        conditions.push((format!("+{}% parameters", e * 100.0), k_c[0], 0.0, *e));
    }
    // Every condition's trajectory, converted before the first evaluation.
    let mut trajs: Vec<JointTrajectory> = Vec::with_capacity(conditions.len());
    for (_, k, _, _) in &conditions {
        trajs.push(if *k == k_c[0] {
            train_traj.clone()
        } else {
            figure8(ctx, *k)?.0
        });
    }
    let nominal_plant = ctx.plant_model(0.0, 0.0)?;
    let g = ctx.gains_pd.clone();
    let pretrain = ctx.cfg.durations.train.last().copied().unwrap_or(180.0);
    let ctl = ctx.controller(&g, Law::Feedforward(ctx.fresh_lwpr(&train_traj)?))?;
    let mut lp = ctx.new_loop(&nominal_plant, ctl, &train_traj)?;
    ctx.train(&mut lp, &train_traj, pretrain)?;
    let Law::Feedforward(model) = lp.controller.law_mut() else {
        unreachable!()
    };
    let n = ctx.nominal.dof();
    let mut rows = Vec::new();
    let mut blended_rows = Vec::new();
    let mut weights = Vec::new();
    let mut shares = Vec::new();
    let blend = ctx.cfg.blend.clone();
    // The prior of the blended rows: what CT knows (the nominal model).
    let mut prior =
        RbdModel::new(ctx.controller_model(), Output::Torque).map_err(ExperimentError::control)?;
    // Evaluate the trained model (learning off) in each condition.
    let mut trained: Box<dyn invdyn_controller::InverseModel> = std::mem::replace(
        model,
        Box::new(
            RbdModel::new(ctx.nominal.clone(), Output::Torque).map_err(ExperimentError::control)?,
        ),
    );
    drop(lp);
    for ((label, k, payload, error), traj) in conditions.into_iter().zip(trajs) {
        let plant = ctx.plant_model(payload, error)?;
        let pd = ctx.pd(&plant, &traj)?;
        // share of the needed torque that the learned feedforward supplies
        let mut ws = Workspace::new(&plant);
        let (mut f, mut tau) = (vec![0.0; n], vec![0.0; n]);
        let mut x = vec![0.0; 3 * n];
        let (mut num, mut den) = (0.0, 0.0);
        for s in 0..traj.len() {
            let (q, qd, qdd) = traj.sample(s);
            x[..n].copy_from_slice(q);
            x[n..2 * n].copy_from_slice(qd);
            x[2 * n..].copy_from_slice(qdd);
            trained
                .predict(&x, &mut f)
                .map_err(ExperimentError::control)?;
            invdyn_dynamics::inverse_dynamics(&plant, &mut ws, q, qd, qdd, &mut tau)
                .map_err(ExperimentError::dynamics)?;
            num += f.iter().map(|v| v * v).sum::<f64>();
            den += tau.iter().map(|v| v * v).sum::<f64>();
        }
        let share = 100.0 * (num / den.max(1e-300)).sqrt();
        // The same share for the blended feedforward w f_LWPR + (1 - w) f_prior.
        let blended_share = match &blend {
            Some(bl) => {
                let (mut std, mut fp) = (vec![0.0; n], vec![0.0; n]);
                let (mut num, mut den) = (0.0, 0.0);
                for s in 0..traj.len() {
                    let (q, qd, qdd) = traj.sample(s);
                    x[..n].copy_from_slice(q);
                    x[n..2 * n].copy_from_slice(qd);
                    x[2 * n..].copy_from_slice(qdd);
                    if !trained
                        .predict_with_uncertainty(&x, &mut f, &mut std)
                        .map_err(ExperimentError::control)?
                    {
                        return Err(ExperimentError::Config(
                            "blend: the learner does not report its uncertainty".into(),
                        ));
                    }
                    invdyn_controller::InverseModel::predict(&mut prior, &x, &mut fp)
                        .map_err(ExperimentError::control)?;
                    invdyn_dynamics::inverse_dynamics(&plant, &mut ws, q, qd, qdd, &mut tau)
                        .map_err(ExperimentError::dynamics)?;
                    for j in 0..n {
                        let w = bl.weight(j, std[j]);
                        num += (w * f[j] + (1.0 - w) * fp[j]).powi(2);
                    }
                    den += tau.iter().map(|v| v * v).sum::<f64>();
                }
                Some(100.0 * (num / den.max(1e-300)).sqrt())
            }
            None => None,
        };
        // the trained LWPR controller, learning off
        let law = Law::Feedforward(trained);
        let ctl = ctx.controller(&g, law)?;
        let mut lp = ctx.new_loop(&plant, ctl, &traj)?;
        let lw = ctx.evaluate(&mut lp, &traj, 1)?;
        // Signals: the conditions on the training trajectory (the same time axis).
        if k == k_c[0] {
            ctx.keep(label.clone());
        }
        let Law::Feedforward(back) = lp.controller.law_mut() else {
            unreachable!()
        };
        trained = std::mem::replace(
            back,
            Box::new(
                RbdModel::new(ctx.nominal.clone(), Output::Torque)
                    .map_err(ExperimentError::control)?,
            ),
        );
        if let (Some(bl), Some(bshare)) = (&blend, blended_share) {
            // The same trained LWPR, blended with the nominal model by its confidence.
            let ctl = ctx.blended_controller(&g, Law::Feedforward(trained), bl)?;
            let mut lp = ctx.new_loop(&plant, ctl, &traj)?;
            let lb = ctx.evaluate(&mut lp, &traj, 1)?;
            if k == k_c[0] {
                ctx.keep(format!("{label}, blended"));
            }
            let c = *lp.controller.counters();
            weights.push(format!(
                "{label} {:.2} (prior dominant in {:.0} % of ticks)",
                c.mean_blend_weight().unwrap_or(f64::NAN),
                100.0 * c.prior_dominated_ticks as f64 / c.blended_ticks.max(1) as f64
            ));
            let Law::Feedforward(back) = lp.controller.law_mut() else {
                unreachable!()
            };
            trained = std::mem::replace(
                back,
                Box::new(
                    RbdModel::new(ctx.nominal.clone(), Output::Torque)
                        .map_err(ExperimentError::control)?,
                ),
            );
            blended_rows.push(Row {
                label: format!("{label}, blended"),
                ours: vec![Some(lb.rms_mm()), Some(pd.rms_mm()), Some(bshare)],
                thesis: vec![None, None, None],
                sd: Vec::new(),
            });
        }
        shares.push((label.clone(), share));
        rows.push(Row {
            label,
            ours: vec![Some(lw.rms_mm()), Some(pd.rms_mm()), Some(share)],
            thesis: vec![None, None, None],
            sd: Vec::new(),
        });
    }
    if let Some(bl) = &blend {
        notes.push(format!(
            "rows `, blended`: the same trained LWPR with its output blended with the nominal rigid-body model (what CT knows) by its own confidence, w = s^2 / (s^2 + std^2) per joint with s = {:?} N m and std = LWPR's confidence bound / sqrt(max activation) (infinite where no receptive field is active); not in the thesis. Mean LWPR weight over the evaluated cycles: {}",
            bl.scale,
            weights.join(", ")
        ));
        notes.push("the blend weighs by how well LWPR knows the *inputs*: on the training trajectory (the payload and parameter-error conditions) it is confident and keeps its output, so a changed plant under known inputs is not detected; at new speeds the inputs are new and the nominal model takes over".into());
    }
    rows.extend(blended_rows);
    let fallen: Vec<&str> = shares
        .iter()
        .filter(|(_, s)| *s < 50.0)
        .map(|(l, _)| l.as_str())
        .collect();
    notes.push(if fallen.is_empty() {
        "LWPR supplies at least half the needed torque in every condition tried".to_string()
    } else {
        format!(
            "LWPR supplies less than half the needed torque (falls back on feedback) at: {}",
            fallen.join(", ")
        )
    });
    notes.push("the thesis reports this qualitatively (4.3): beyond 0.3 Hz, 1 kg and 10 % error LWPR predicts ~0".into());
    Ok(Table {
        caption: format!(
            "Section 4.3: generalisation of LWPR trained {pretrain} s on the 0.25 Hz figure-8"
        ),
        columns: vec![
            "LWPR [mm]".into(),
            "PD [mm]".into(),
            "LWPR share of torque [%]".into(),
        ],
        rows,
    })
}
