//! Chapter 5 of the thesis (Tables 5.1 and 5.2): learners initialised with prior
//! knowledge (the full rigid-body model, or only its gravity vector, both with 10 % error
//! in every inertial and friction parameter) tracking the asterisk on a PUMA 560 with
//! Coulomb and viscous friction; computed torque with the erroneous model for comparison.
//!
//! Learners run as learned feedforward, `u = K_p e + K_d e' + f(q_d, qd_d, qdd_d)` with `f`
//! starting as the prior (so at first a learner with the RBD prior behaves as feedforward
//! control with the prior model) and learning online from the measured state and applied
//! torque; without a prior the feedback alone acts at first. Errors are per-joint RMS joint errors in degrees over the first cycle and over
//! the cycle after the training time, learning on throughout. Each learner is also run
//! with updates at the full 1 kHz (the thesis' rates were 400 Hz for LWPR and 100 Hz for
//! the GPs, limited by its hardware).
//!
//! The summary's `signals` (see the module `experiments`): `time` and `joints/desired`
//! of one asterisk cycle (on the time axis of its phase), `joints/<label>` of the cycle
//! behind every row of the table (Figures 5.4-5.7), and `cycles/<run>` with the RMS error
//! of every complete cycle of each run, per joint, deg.

use std::sync::Arc;
use std::time::Instant;

use invdyn_controller::{AdaptiveConfig, Gains, Output, TrainingAcceleration};
use invdyn_dynamics::Model;
use invdyn_lwpr::LwprConfig;
use invdyn_sim::trajectory::JointTrajectory;
use invdyn_sim::{CoulombModel, PlantConfig, SensorConfig};
use serde::{Deserialize, Serialize};

use super::cycles::{CycleTrace, trace_signals};
use super::definition::{
    AsteriskSection, Gains as GainsSection, Kind, ModelSection, Rates, gp_section,
};
use super::hyper_init::{BabblingBatch, HyperInit};
use super::plan::{ControllerSpec, Init, JOINTS, Law, Learned, Learner, Phase, Prior, RunSpec};
use super::progress::Progress;
use super::rig::Rig;
use super::run_log::LogSettings;
use super::runner::{self, RunRecord};
use super::setup::{LEARNING_COSTS, check_lwpr, resolve_lwpr_norm, torque_gains};
use super::summary::Summary;
use super::{ExperimentError, Outcome, Row, RunOptions, Table, limits, thesis};

/// The control period, s (1 kHz).
pub(crate) use limits::DT;

/// The TOML definition of a chapter-5 experiment (the format: `docs/experiments.md`).
///
/// Validated whole before anything is simulated: `rates.lwpr_hz` and `rates.gp_hz` in
/// `(0, MAX_RATE_HZ]`, `gp.capacity` at most [`limits::MAX_GP_CAPACITY`], the asterisk
/// at most [`limits::MAX_TRAJECTORY_S`] and all runs at most
/// [`limits::MAX_SIMULATED_TICKS`] ticks (see [`super::limits`]).
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Ch5Config {
    /// Always `ch5`.
    pub kind: Kind,
    /// Experiment name.
    pub name: String,
    /// `full-prior` (Table 5.1: the learners' prior is the rigid-body model) or
    /// `gravity-prior` (Table 5.2: only its gravity vector).
    pub table: String,
    /// Robot.
    pub robot: String,
    /// `--quick` divides the training time by this.
    pub quick_divisor: f64,
    /// `error`: the relative error of every inertial and friction parameter of CT's
    /// model and of the learners' prior.
    pub model: ModelSection,
    /// The asterisk (5.3.1).
    pub trajectory: AsteriskSection,
    /// Error dynamics and torque limit (`limit` required).
    pub gains: GainsSection,
    /// `lwpr_hz` (thesis: 400) and `gp_hz` (thesis: 100).
    pub rates: Rates,
    /// `train`: training time before the final evaluation, s.
    pub durations: Ch5Durations,
    /// The GP learners' settings (`GpConfig` keys: `capacity`, `hyper_trust`, ...) and
    /// `hyper_init` (`data` or `babbling`: thesis 5.3, optimised offline on the
    /// `[babbling]` batch).
    #[serde(default)]
    pub gp: Option<toml::Value>,
    /// LWPR parameters.
    pub lwpr: toml::Value,
    /// A second LWPR configuration run beside the first at the thesis rate (rows
    /// `LWPR (alt), ...`), e.g. inputs divided by the desired trajectory's standard
    /// deviations (`norm_in = "std"`) with a matching `init_D`.
    #[serde(default)]
    pub lwpr_alt: Option<toml::Value>,
    /// The motor-babbling batch of `gp.hyper_init = "babbling"`.
    #[serde(default)]
    pub babbling: Option<BabblingBatch>,
}

/// Chapter 5's `[durations]`.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Ch5Durations {
    /// Training time before the final evaluation, s.
    pub train: f64,
}

/// `nominal` with `1 + error` on every inertial and friction parameter; gravity only if
/// `gravity` (the chapter-5 priors).
pub(crate) fn prior_model(
    nominal: &Model,
    error: f64,
    gravity: bool,
) -> Result<Model, ExperimentError> {
    let m = nominal
        .with_parameter_error(
            error,
            invdyn_dynamics::ParameterError::INERTIAL_AND_FRICTION,
        )
        .map_err(ExperimentError::dynamics)?;
    Ok(if gravity { m.gravity_only() } else { m })
}

impl Ch5Config {
    /// Checks the whole definition against the robot (`n` joints) before anything is
    /// simulated: types, ranges and finiteness of every key, the learner configurations
    /// (each learner is built once), and the ticks of all runs (with `scale`, the
    /// `--quick` divisor or 1) against [`limits::MAX_SIMULATED_TICKS`].
    fn validate(&self, n: usize, scale: f64) -> Result<u64, ExperimentError> {
        use limits::bad;
        if self.kind != Kind::Ch5 {
            return Err(bad(format!("kind `{}` is not `ch5`", self.kind.as_str())));
        }
        self.gravity()?;
        limits::quick_divisor(self.quick_divisor)?;
        self.model.validate()?;
        if self.model.prior.is_some() {
            return Err(bad(
                "`model.prior` is set by the table here (`full-prior` or `gravity-prior`)",
            ));
        }
        let len = self.trajectory.validate(n, &self.robot)?;
        self.gains.validate(true)?;
        self.rates.get("lwpr_hz")?;
        self.rates.get("gp_hz")?;
        let lwpr = lwpr_config("lwpr", &self.lwpr)?;
        check_lwpr("lwpr", &lwpr, 3 * n, n)?;
        if let Some(v) = &self.lwpr_alt {
            check_lwpr("lwpr_alt", &lwpr_config("lwpr_alt", v)?, 3 * n, n)?;
        }
        let (gp, hyper_init) = self.gp_config()?;
        let capacity = gp
            .capacity
            .ok_or_else(|| bad("`gp.capacity` is needed (thesis: 35)"))?;
        limits::gp_capacity("gp.capacity", capacity)?;
        match (hyper_init, &self.babbling) {
            (HyperInit::Babbling, None) => {
                return Err(bad(
                    "`gp.hyper_init = \"babbling\"` needs a `[babbling]` table",
                ));
            }
            (_, Some(b)) => b.validate()?,
            _ => {}
        }
        invdyn_sogp::Sogp::new(gp.clone(), 3 * n, n).map_err(|e| bad(format!("gp: {e}")))?;
        invdyn_sogp::Spgp::new(gp, 3 * n, n).map_err(|e| bad(format!("gp: {e}")))?;
        // Every run is its first cycle, the training time and one more cycle.
        let train = limits::ticks("durations.train", self.durations.train, scale)?;
        let runs = if self.lwpr_alt.is_some() { 10 } else { 9 };
        let mut b = limits::Budget::default();
        b.add("every run's two cycles", runs, 2 * len)?;
        b.add("durations.train", runs, train)?;
        Ok(b.total())
    }

    /// Whether the learners' prior is the gravity vector only (`table`).
    fn gravity(&self) -> Result<bool, ExperimentError> {
        match self.table.as_str() {
            "full-prior" => Ok(false),
            "gravity-prior" => Ok(true),
            t => Err(limits::bad(format!(
                "table `{t}` is not `full-prior` or `gravity-prior`"
            ))),
        }
    }

    /// The GP configuration of the SOGP and SPGP runs and how their hyperparameters
    /// start.
    fn gp_config(&self) -> Result<(invdyn_sogp::GpConfig, HyperInit), ExperimentError> {
        gp_section(self.gp.as_ref())
    }
}

/// An `[lwpr]`-like table of a definition as an LWPR configuration.
fn lwpr_config(key: &str, v: &toml::Value) -> Result<LwprConfig, ExperimentError> {
    LwprConfig::from_toml_str(&toml::to_string(v).map_err(ExperimentError::io)?)
        .map_err(|e| ExperimentError::Config(format!("{key}: {e}")))
}

/// Parses and validates a chapter-5 definition; returns it, its robot, the `--quick`
/// divisor in force and the ticks all its runs simulate.
fn prepare(text: &str, opts: &RunOptions) -> Result<(Ch5Config, Model, f64, u64), ExperimentError> {
    let cfg: Ch5Config =
        toml::from_str(text).map_err(|e| ExperimentError::Config(e.to_string()))?;
    let plant_model = Model::load(&cfg.robot).map_err(ExperimentError::dynamics)?;
    limits::quick_divisor(cfg.quick_divisor)?;
    let scale = if opts.quick { cfg.quick_divisor } else { 1.0 };
    let ticks = cfg.validate(plant_model.dof(), scale)?;
    Ok((cfg, plant_model, scale, ticks))
}

/// Checks a chapter-5 definition whole, as [`run`] does before simulating anything.
pub fn check(text: &str, opts: &RunOptions) -> Result<(), ExperimentError> {
    prepare(text, opts).map(drop)
}

/// The rig of chapter 5's runs: the PUMA 560 with the Robotics Toolbox's friction under
/// torque control, ideal sensors, the learning clock, one trajectory (the asterisk
/// `traj` of `star`), and `model` as what the controllers know. Feedforward gains give
/// every joint the error dynamics of `gains` for its inertia at the asterisk's centre
/// (as in chapter 4); no offline data, full length, no progress, no log.
pub(crate) fn asterisk_rig(
    plant_model: &Model,
    model: Model,
    traj: JointTrajectory,
    star: &AsteriskSection,
    gains: &GainsSection,
) -> Result<Rig, ExperimentError> {
    let n = plant_model.dof();
    Ok(Rig {
        plants: vec![plant_model.clone()],
        plant_config: PlantConfig {
            coulomb: CoulombModel::default(),
            ..PlantConfig::default()
        },
        sensors: SensorConfig::default(),
        model,
        output: Output::Torque,
        gains: torque_gains(plant_model, &star.centre_q, gains.omega, gains.zeta)?,
        gains_ct: Gains::from_natural_frequency(n, gains.ct_omega(), gains.zeta),
        limits: vec![gains.limit(); n],
        costs: LEARNING_COSTS,
        acceleration: TrainingAcceleration::Measured,
        adaptive: AdaptiveConfig::default(),
        trajectories: vec![traj],
        tool_paths: vec![None],
        payload_site: nalgebra::Vector3::zeros(),
        babbling: None,
        gp_babbling_every: 1,
        hyper_batch: None,
        scale: 1.0,
        progress: Progress::default(),
        log: None,
    })
}

/// Runs a chapter-5 experiment from its TOML text.
pub fn run(text: &str, opts: &RunOptions) -> Result<Outcome, ExperimentError> {
    let wall = Instant::now();
    let (cfg, plant_model, scale, total_ticks) = prepare(text, opts)?;
    let progress = Progress::from_options(opts, total_ticks, "ticks");
    let gravity = cfg.gravity()?;
    let (gp_cfg, hyper_init) = cfg.gp_config()?;
    let (lh, gh) = (cfg.rates.get("lwpr_hz")?, cfg.rates.get("gp_hz")?);
    let n = plant_model.dof();
    // CT's model: every inertial and friction parameter off by `model.error`; the
    // learners' prior: that model, or only its gravity vector.
    let ct_model = prior_model(&plant_model, cfg.model.error, false)?;
    let prior = if gravity { Prior::Gravity } else { Prior::Rbd };
    let mut lwpr_cfg = lwpr_config("lwpr", &cfg.lwpr)?;
    // The asterisk around the tool position of `centre_q`, orientation held.
    let traj = cfg.trajectory.tabulate(&plant_model)?;
    resolve_lwpr_norm(&mut lwpr_cfg, &traj)?;
    // Thesis 5.3: the GPs' initial hyperparameters from a motor-babbling batch.
    let batch = match (hyper_init, &cfg.babbling) {
        (HyperInit::Babbling, Some(b)) => Some(Arc::new(b.record(&plant_model, &traj)?)),
        _ => None,
    };
    let lwpr_alt_cfg = match &cfg.lwpr_alt {
        Some(v) => {
            let mut c = lwpr_config("lwpr_alt", v)?;
            resolve_lwpr_norm(&mut c, &traj)?;
            Some(c)
        }
        None => None,
    };
    let rig = Rig {
        hyper_batch: batch.clone(),
        scale,
        progress: progress.clone(),
        log: opts.out.as_ref().map(|_| LogSettings::default()),
        ..asterisk_rig(
            &plant_model,
            ct_model,
            traj.clone(),
            &cfg.trajectory,
            &cfg.gains,
        )?
    };
    let init = if batch.is_some() {
        Init::Hyperparameters
    } else {
        Init::Fresh
    };
    // Every learner as learned feedforward, its fallback the table's prior; one
    // hyperparameter step every tick (a bounded work unit, `learn_step_flops`).
    let learned = |learner: Learner, with_prior: bool, hz: f64| {
        ControllerSpec::new(Law::Learned(Box::new(Learned {
            learner,
            prior: with_prior.then_some(prior),
            init,
            update_hz: hz,
            background_hz: None,
        })))
        .with_fallback(Some(prior))
    };
    let lwpr = |with_prior: bool, hz: f64| learned(Learner::Lwpr(lwpr_cfg.clone()), with_prior, hz);
    let sogp = |with_prior: bool, hz: f64| learned(Learner::Sogp(gp_cfg.clone()), with_prior, hz);
    let spgp = |hz: f64| learned(Learner::Spgp(gp_cfg.clone()), true, hz);
    // The first cycle, the training time and the cycle after it, learning throughout.
    let phases = vec![
        Phase::cycles(0, 1).recording(JOINTS),
        Phase::seconds(0, cfg.durations.train),
        Phase::cycles(0, 1).recording(JOINTS),
    ];
    let mut specs: Vec<RunSpec> = [
        (
            "CT (erroneous model)".to_string(),
            ControllerSpec::new(Law::ComputedTorque).with_fallback(Some(prior)),
        ),
        (format!("LWPR ({lh} Hz)"), lwpr(true, lh)),
        ("LWPR (1 kHz)".to_string(), lwpr(true, 1000.0)),
        (format!("SPGP ({gh} Hz)"), spgp(gh)),
        ("SPGP (1 kHz)".to_string(), spgp(1000.0)),
        (format!("SOGP ({gh} Hz)"), sogp(true, gh)),
        ("SOGP (1 kHz)".to_string(), sogp(true, 1000.0)),
        (format!("LWPR, no prior ({lh} Hz)"), lwpr(false, lh)),
        (format!("SOGP, no prior ({gh} Hz)"), sogp(false, gh)),
    ]
    .into_iter()
    .map(|(label, c)| RunSpec::new(label, c, phases.clone()))
    .collect();
    if let Some(c) = &lwpr_alt_cfg {
        specs.push(RunSpec::new(
            format!("LWPR (alt) ({lh} Hz)"),
            learned(Learner::Lwpr(c.clone()), true, lh),
            phases.clone(),
        ));
    }
    let runs = runner::run_all(&rig, &specs, opts.seed)?;
    let [ct, l, l_full, sp, sp_full, so, so_full, l_none, so_none] =
        [0, 1, 2, 3, 4, 5, 6, 7, 8].map(|i| &runs[i]);
    let l_alt = runs.get(9);
    let first = |r: &RunRecord| r.joints(0).map(<[f64]>::to_vec);
    let last = |r: &RunRecord| r.joints(2).map(<[f64]>::to_vec);
    let t = cfg.durations.train;
    let thesis = thesis::table(if gravity { "5.2" } else { "5.1" })?;
    // The thesis' rows in its order: LWPR, SPGP, SOGP, each initial then final.
    let keys: Vec<&str> = thesis.keys().collect();
    let with_avg = |v: &[f64]| -> Vec<Option<f64>> {
        let mut o: Vec<Option<f64>> = v.iter().map(|x| Some(*x)).collect();
        o.push(Some(v.iter().sum::<f64>() / v.len() as f64));
        o
    };
    // A row: its label, our figures, the thesis' row (key) if it has one.
    let row = |label: String, v: Vec<f64>, key: Option<usize>| -> Result<Row, ExperimentError> {
        Ok(Row {
            label,
            ours: with_avg(&v),
            thesis: match key.and_then(|k| keys.get(k)) {
                Some(k) => thesis.row(k)?,
                None => vec![None; n + 1],
            },
            sd: Vec::new(),
        })
    };
    let hi = hyper_init.label();
    // Every row with the run and phase (0: first cycle, 2: after training) behind it.
    let mut behind: Vec<(String, &RunRecord, usize, Option<usize>)> = vec![
        ("CT (erroneous model)".into(), ct, 2, None),
        (format!("LWPR, Initial ({lh} Hz)"), l, 0, Some(0)),
        (format!("LWPR, {t}s ({lh} Hz)"), l, 2, Some(1)),
        (format!("SPGP, Initial ({gh} Hz, {hi})"), sp, 0, Some(2)),
        (format!("SPGP, {t}s ({gh} Hz, {hi})"), sp, 2, Some(3)),
        (format!("SOGP, Initial ({gh} Hz, {hi})"), so, 0, Some(4)),
        (format!("SOGP, {t}s ({gh} Hz, {hi})"), so, 2, Some(5)),
        (format!("LWPR, {t}s (1 kHz)"), l_full, 2, None),
        (format!("SPGP, {t}s (1 kHz, {hi})"), sp_full, 2, None),
        (format!("SOGP, {t}s (1 kHz, {hi})"), so_full, 2, None),
        ("LWPR, no prior, Initial".into(), l_none, 0, None),
        (format!("SOGP, no prior, Initial ({hi})"), so_none, 0, None),
    ];
    if let Some(a) = l_alt {
        behind.push((format!("LWPR (alt), Initial ({lh} Hz)"), a, 0, None));
        behind.push((format!("LWPR (alt), {t}s ({lh} Hz)"), a, 2, None));
    }
    let mut rows = Vec::new();
    let mut kept: Vec<(String, CycleTrace)> = Vec::new();
    for (label, r, p, key) in &behind {
        let v = if *p == 0 { first(r)? } else { last(r)? };
        rows.push(row(label.clone(), v, *key)?);
        // Signals: the cycle behind every row.
        if let Some(tr) = &r.phases[*p].trace {
            kept.push((label.clone(), tr.clone()));
        }
    }
    let mut signals = trace_signals(&kept, DT);
    // The per-cycle errors of every run in the signals.
    for r in &runs {
        signals.insert(format!("cycles/{}", r.label), r.cycles.to_json());
    }
    let table = Table {
        caption: thesis.caption().into(),
        columns: (1..=n)
            .map(|j| format!("joint {j}"))
            .chain(std::iter::once("Avg".to_string()))
            .collect(),
        rows,
    };
    let mut notes = vec![
        format!(
            "prior: {} model with +{} % on every inertial and friction parameter; plant: the PUMA 560 with RTB friction",
            if gravity {
                "gravity-only"
            } else {
                "rigid-body"
            },
            cfg.model.error * 100.0
        ),
        format!(
            "asterisk: rays of {} m, strokes of {} s, around the tool position at centre_q; learners as feedforward u = PD + f(x_d), learning throughout",
            cfg.trajectory.radius, cfg.trajectory.stroke_time
        ),
    ];
    if l_alt.is_some() {
        notes.push(
            "LWPR (alt): the [lwpr_alt] settings (shipped: inputs divided by the desired trajectory's standard deviations, init_D = 5); with the thesis' init_D = 0.05 on raw inputs every receptive field spans most of the trajectory (qdd dominates the distance), so its linear models are used far from their centres".into(),
        );
    }
    if let Some(r) = gp_cfg.hyper_trust {
        notes.push(format!(
            "SOGP and SPGP rows: online hyperparameter learning within a trust region of {r} (in log units) about the initial hyperparameters (hyper_trust; without it the SOGP's learned noise falls to its floor and the wrist joint runs away)"
        ));
    }
    if opts.quick {
        notes.push(format!(
            "quick mode: training time divided by {}",
            cfg.quick_divisor
        ));
    }
    progress.finish();
    let records: Vec<&RunRecord> = runs.iter().collect();
    let log_path = super::run_log::write_to(opts.out.as_deref(), &records)?;
    let summary = Summary {
        name: &cfg.name,
        opts,
        settings: &cfg,
        table: &table,
        notes: &notes,
        signals,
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
