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
    AdaptiveConfig, AdaptiveFriction, Blend, Costs, Gains, Output, TrainingAcceleration,
};
use invdyn_dynamics::ik::{IkOptions, IkTarget, inverse_kinematics};
use invdyn_dynamics::{Model, Workspace, forward_kinematics};
use invdyn_lwpr::LwprConfig;
use invdyn_sim::trajectory::{
    Figure8, Figure8Shape, IkConversion, JointTrajectory, PeForm, PersistentExcitation,
    WristOscillation, to_joint_space,
};
use invdyn_sim::{CoulombModel, PlantConfig, SensorConfig};
use nalgebra::{Unit, Vector3};
use serde::{Deserialize, Serialize};

use super::closed_loop::Errors;
use super::cycles::trace_signals;
use super::definition::{Gains as GainsSection, Kind, Rates};
use super::limits::DT;
use super::plan::{ControllerSpec, Init, Law, Learned, Learner, Phase, RunSpec, TASK};
use super::progress::Progress;
use super::rig::Rig;
use super::run_log::LogSettings;
use super::runner::{self, RunRecord};
use super::setup::{resolve_lwpr_norm, torque_gains};
use super::summary::Summary;
use super::{ExperimentError, Outcome, RunOptions, limits};
use tables::{generalisation, sim1, sim4, sim23};

mod sweep;
mod tables;

pub(crate) use sweep::sweep_bench;

/// The TOML definition of a chapter-4 experiment.
///
/// Validated whole before anything is simulated: rates in `(0, MAX_RATE_HZ]`, durations
/// finite and positive, every cycle at most [`limits::MAX_TRAJECTORY_S`] and the whole
/// run at most [`limits::MAX_SIMULATED_TICKS`] ticks (see [`super::limits`]).
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Ch4Config {
    /// Always `ch4`.
    pub kind: Kind,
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
    /// Error dynamics of the feedback gains and the torque limit (`limit` required).
    pub gains: GainsSection,
    /// `lwpr_hz`: LWPR's update rate.
    pub rates: Rates,
    /// Adaptive computed torque.
    pub act: ActConfig,
    /// Durations, s.
    pub durations: Durations,
    /// What the true plant has that the controllers do not know.
    #[serde(default)]
    pub plant: Perturbation,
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

/// Adaptive computed torque settings.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ActConfig {
    /// Adaptive gain (the thesis uses 0.01).
    pub gamma: f64,
    /// Ticks between parameter updates.
    pub update_every: u32,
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

/// What the chapter-4 tables share: the definition, the robot and the rig every run of
/// the table uses (its plants and trajectories are the table's).
struct Ch4 {
    cfg: Ch4Config,
    lwpr_hz: f64,
    nominal: Model,
    scale: f64,
    seed: u64,
    lwpr_cfg: LwprConfig,
    rig: Rig,
}

fn cfg_err(e: impl std::fmt::Display) -> ExperimentError {
    ExperimentError::Config(e.to_string())
}

/// One settling cycle (learning off), then one evaluated cycle: how PD, CT and a
/// trained learner are measured.
fn settle_and_evaluate(traj: usize) -> [Phase; 2] {
    [Phase::cycles(traj, 1).learning(false), evaluated(traj)]
}

/// One evaluated cycle, learning off, task errors and a trace.
fn evaluated(traj: usize) -> Phase {
    Phase::cycles(traj, 1).learning(false).recording(TASK)
}

impl Ch4 {
    /// The true plant for a condition.
    fn plant_model(&self, payload: f64, error: f64) -> Result<Model, ExperimentError> {
        plant_model(&self.nominal, self.cfg.plant.friction, payload, error)
    }

    /// The table's rig on these plants (0: the nominal one) and trajectories.
    fn with(&mut self, plants: Vec<Model>, trajectories: Vec<JointTrajectory>) {
        self.rig.tool_paths = vec![None; trajectories.len()];
        self.rig.plants = plants;
        self.rig.trajectories = trajectories;
    }

    /// LWPR feedforward for the task `traj` (which resolves `norm_in = "std"`).
    fn lwpr(&self, traj: &JointTrajectory) -> Result<ControllerSpec, ExperimentError> {
        let mut cfg = self.lwpr_cfg.clone();
        resolve_lwpr_norm(&mut cfg, traj)?;
        Ok(ControllerSpec::new(Law::Learned(Box::new(Learned {
            learner: Learner::Lwpr(cfg),
            prior: None,
            init: Init::Fresh,
            update_hz: self.lwpr_hz,
            background_hz: None,
        }))))
    }

    /// Every run, in parallel; the records in order.
    fn run(&self, specs: &[RunSpec]) -> Result<Vec<RunRecord>, ExperimentError> {
        runner::run_all(&self.rig, specs, self.seed)
    }

    /// The ACT run on plant `c` of trajectory `traj`: adaptation for the stated time,
    /// then one cycle evaluated with adaptation off.
    fn act(&self, label: String, c: usize, friction: AdaptiveFriction) -> RunSpec {
        RunSpec::new(
            label,
            ControllerSpec::new(Law::Adaptive(friction)),
            vec![Phase::seconds(0, self.cfg.durations.act), evaluated(0)],
        )
        .on_plant(c)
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
        use limits::{all_finite, bad, finite, non_negative, positive, ticks};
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
        if self.kind != Kind::Ch4 {
            return Err(bad(format!("kind `{}` is not `ch4`", self.kind.as_str())));
        }
        self.gains.validate(true)?;
        self.rates.get("lwpr_hz")?;
        if self.act.update_every == 0 {
            return Err(bad("`act.update_every` must be at least 1"));
        }
        positive("act.gamma", self.act.gamma)?;
        let d = &self.durations;
        for (i, v) in d.train.iter().enumerate() {
            positive(&format!("durations.train[{i}]"), *v)?;
        }
        non_negative("durations.extra", d.extra)?;
        non_negative("durations.act", d.act)?;
        non_negative("durations.after_babbling", d.after_babbling)?;
        let p = &self.plant;
        for (i, v) in p.payloads_kg.iter().enumerate() {
            non_negative(&format!("plant.payloads_kg[{i}]"), *v)?;
        }
        for (i, v) in p.param_errors.iter().enumerate() {
            let key = format!("plant.param_errors[{i}]");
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
                "table `{table}` needs two conditions (plant.{}), got {}",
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
fn figure8(ctx: &Ch4, k_c: f64) -> Result<(JointTrajectory, f64), ExperimentError> {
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

fn pe(ctx: &Ch4) -> Result<JointTrajectory, ExperimentError> {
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
/// definition, its robot, the `--quick` divisor in force and the ticks it simulates.
fn prepare(text: &str, opts: &RunOptions) -> Result<(Ch4Config, Model, f64, u64), ExperimentError> {
    let cfg: Ch4Config = toml::from_str(text).map_err(cfg_err)?;
    let nominal = Model::load(&cfg.robot).map_err(ExperimentError::dynamics)?;
    limits::quick_divisor(cfg.quick_divisor)?;
    let scale = if opts.quick { cfg.quick_divisor } else { 1.0 };
    let ticks = cfg.validate(&nominal, scale)?;
    Ok((cfg, nominal, scale, ticks))
}

/// Checks a chapter-4 definition whole, as [`run`] does before simulating anything.
pub fn check(text: &str, opts: &RunOptions) -> Result<(), ExperimentError> {
    prepare(text, opts).map(drop)
}

/// What the tables share, from a checked definition: the nominal robot, gains, rates,
/// ACT and LWPR settings on a rig without plants or trajectories yet (each table sets
/// its own); `out`: runs keep a log.
fn setup(
    cfg: Ch4Config,
    nominal: Model,
    scale: f64,
    seed: u64,
    progress: Progress,
    out: bool,
) -> Result<Ch4, ExperimentError> {
    let n = nominal.dof();
    let lwpr_cfg = cfg.lwpr_config()?;
    // Gains: CT/ACT acceleration gains; PD/FF torque gains scaled by each joint's inertia.
    let g = &cfg.gains;
    let gains_ct = Gains::from_natural_frequency(n, g.ct_omega(), g.zeta);
    let gains_pd = torque_gains(&nominal, &cfg.trajectory.ik_seed, g.omega, g.zeta)?;
    let lwpr_hz = cfg.rates.get("lwpr_hz")?;
    // What the model-based controllers know: the nominal model, with friction if the
    // plant has friction.
    let known = if cfg.plant.friction {
        nominal.clone()
    } else {
        nominal.without_friction()
    };
    let rig = Rig {
        plants: Vec::new(),
        plant_config: PlantConfig {
            coulomb: if cfg.plant.friction {
                CoulombModel::default()
            } else {
                CoulombModel::Off
            },
            ..PlantConfig::default()
        },
        sensors: SensorConfig::default(),
        model: known,
        output: Output::Torque,
        gains: gains_pd,
        gains_ct,
        limits: vec![g.limit(); n],
        costs: Costs::default(),
        acceleration: TrainingAcceleration::Measured,
        adaptive: AdaptiveConfig {
            gamma: cfg.act.gamma,
            update_every: cfg.act.update_every,
            ..AdaptiveConfig::default()
        },
        trajectories: Vec::new(),
        tool_paths: Vec::new(),
        payload_site: Vector3::zeros(),
        babbling: None,
        gp_babbling_every: 1,
        hyper_batch: None,
        scale,
        progress,
        log: out.then(LogSettings::default),
    };
    Ok(Ch4 {
        cfg,
        lwpr_hz,
        nominal,
        scale,
        seed,
        lwpr_cfg,
        rig,
    })
}

/// Runs a chapter-4 experiment from its TOML text.
pub fn run(text: &str, opts: &RunOptions) -> Result<Outcome, ExperimentError> {
    let wall = Instant::now();
    let (cfg, nominal, scale, total_ticks) = prepare(text, opts)?;
    let lwpr_hz = cfg.rates.get("lwpr_hz")?;
    let omega = cfg.gains.omega;
    let progress = Progress::from_options(opts, total_ticks, "ticks");
    let mut ch = setup(
        cfg.clone(),
        nominal,
        scale,
        opts.seed,
        progress.clone(),
        opts.out.is_some(),
    )?;
    let mut notes: Vec<String> = vec![format!(
        "LWPR learns online inside its own feedforward controller (PD with the same gains plus the LWPR output, updates at {} Hz from the measured state and applied torque), not under a separate low-gain PD; gains are our choice (error dynamics at {} rad/s), the thesis gives none",
        lwpr_hz, omega
    )];
    let done = match cfg.table.as_str() {
        "sim1" => sim1(&mut ch, &mut notes)?,
        "sim2" | "sim3" => sim23(&mut ch, &mut notes)?,
        "sim4" => sim4(&mut ch, &mut notes)?,
        // `validate` has checked the table's name.
        _ => generalisation(&mut ch, &mut notes)?,
    };
    progress.finish();
    let records: Vec<&RunRecord> = done.runs.iter().collect();
    let log_path = super::run_log::write_to(opts.out.as_deref(), &records)?;
    if opts.quick {
        notes.push(format!(
            "quick mode: every duration divided by {}",
            cfg.quick_divisor
        ));
    }
    let table = done.table;
    let summary = Summary {
        name: &cfg.name,
        opts,
        settings: &cfg,
        table: &table,
        notes: &notes,
        signals: trace_signals(&done.kept, DT),
        log: log_path.as_ref(),
        runs: &records,
        started: wall,
    }
    .to_json()?;
    Ok(Outcome {
        table,
        summary,
        log_path,
    })
}
