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

use std::time::Instant;

use invdyn_controller::{
    Controller, ControllerConfig, Gains, InverseModel, Law, LwprModel, Output, RbdModel, RbdPrior,
    Schedule, SogpModel, SpgpModel, TickReport, gp_prior, lwpr_prior,
};
use invdyn_dynamics::{Model, Workspace, forward_kinematics};
use invdyn_lwpr::{Lwpr, LwprConfig};
use invdyn_sim::trajectory::{Asterisk, IkConversion, to_joint_space};
use invdyn_sim::{CoulombModel, Plant, PlantConfig, SensorConfig, Sensors};
use serde::{Deserialize, Serialize};
use serde_json::json;

use super::closed_loop::Loop;
use super::cycles::{CycleErrors, CycleTrace, trace_signals};
use super::hyper_init::{BabblingBatch, HyperInit};
use super::progress::Progress;
use super::setup::{check_lwpr, learning_clock, resolve_lwpr_norm, torque_gains};
use super::{ExperimentError, Outcome, Row, RunOptions, Table, limits};

/// The control period, s (1 kHz).
pub(crate) use limits::DT;

/// The TOML definition of a chapter-5 experiment.
///
/// Validated whole before anything is simulated: `lwpr_hz` and `gp_hz` in
/// `(0, MAX_RATE_HZ]`, `capacity` at most [`limits::MAX_GP_CAPACITY`], the asterisk at
/// most [`limits::MAX_TRAJECTORY_S`] and all runs at most
/// [`limits::MAX_SIMULATED_TICKS`] ticks (see [`super::limits`]).
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Ch5Config {
    /// Experiment name.
    pub name: String,
    /// `full` (Table 5.1) or `gravity` (Table 5.2).
    pub prior: String,
    /// Robot.
    pub robot: String,
    /// `--quick` divides the training time by this.
    pub quick_divisor: f64,
    /// Relative error of every inertial and friction parameter of the prior.
    pub prior_error: f64,
    /// Asterisk: centre configuration (the centre is its tool position), ray length (m)
    /// and stroke time (s).
    pub centre_q: Vec<f64>,
    /// Ray length, m.
    pub radius: f64,
    /// Stroke time, s.
    pub stroke_time: f64,
    /// Training time before the final evaluation, s.
    pub train_s: f64,
    /// Natural frequency of the error dynamics, rad/s.
    pub omega: f64,
    /// LWPR update rate, Hz (thesis: 400).
    pub lwpr_hz: f64,
    /// GP update rate, Hz (thesis: 100).
    pub gp_hz: f64,
    /// Basis vectors / pseudo-inputs.
    pub capacity: usize,
    /// Torque limit, N m.
    pub torque_limit: f64,
    /// LWPR parameters.
    pub lwpr: toml::Value,
    /// A second LWPR configuration run beside the first at the thesis rate (rows
    /// `LWPR (alt), ...`), e.g. inputs divided by the desired trajectory's standard
    /// deviations (`norm_in = "std"`) with a matching `init_D`.
    #[serde(default)]
    pub lwpr_alt: Option<toml::Value>,
    /// How the GPs' initial hyperparameters are chosen: `"data"` (default) or
    /// `"babbling"` (thesis 5.3: optimised offline on the `[babbling]` batch).
    #[serde(default)]
    pub hyper_init: HyperInit,
    /// The motor-babbling batch of `hyper_init = "babbling"`.
    #[serde(default)]
    pub babbling: Option<BabblingBatch>,
    /// Trust region of the GPs' online hyperparameter learning
    /// (`invdyn_sogp::GpConfig::hyper_trust`; absent: unconstrained, as the thesis).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub hyper_trust: Option<f64>,
}

struct Run {
    first: Vec<f64>,
    last: Vec<f64>,
    /// The first and last cycles, for the signals.
    first_trace: CycleTrace,
    last_trace: CycleTrace,
    /// Per-cycle errors of the whole run.
    cycles: CycleErrors,
    /// The run's tick statistics on the deterministic learning clock, and in wall time.
    ticks: (TickReport, TickReport),
}

fn per_joint_deg(sq: &[f64], n: usize) -> Vec<f64> {
    sq.iter()
        .map(|s| (s / n.max(1) as f64).sqrt().to_degrees())
        .collect()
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
        use limits::{all_finite, bad, positive, rate};
        if !matches!(self.prior.as_str(), "full" | "gravity") {
            return Err(bad(format!(
                "prior `{}` is not `full` or `gravity`",
                self.prior
            )));
        }
        limits::quick_divisor(self.quick_divisor)?;
        if !(self.prior_error.is_finite() && self.prior_error > -1.0) {
            return Err(bad(format!(
                "`prior_error` must be finite and above -1, got {}",
                self.prior_error
            )));
        }
        if self.centre_q.len() != n {
            return Err(bad(format!(
                "`centre_q` has {} values, {} has {n} joints",
                self.centre_q.len(),
                self.robot
            )));
        }
        all_finite("centre_q", &self.centre_q)?;
        positive("radius", self.radius)?;
        positive("stroke_time", self.stroke_time)?;
        positive("omega", self.omega)?;
        positive("torque_limit", self.torque_limit)?;
        rate("lwpr_hz", self.lwpr_hz)?;
        rate("gp_hz", self.gp_hz)?;
        limits::gp_capacity("capacity", self.capacity)?;
        let lwpr = lwpr_config("lwpr", &self.lwpr)?;
        check_lwpr("lwpr", &lwpr, 3 * n, n)?;
        if let Some(v) = &self.lwpr_alt {
            check_lwpr("lwpr_alt", &lwpr_config("lwpr_alt", v)?, 3 * n, n)?;
        }
        match (self.hyper_init, &self.babbling) {
            (HyperInit::Babbling, None) => {
                return Err(bad(
                    "`hyper_init = \"babbling\"` needs a `[babbling]` table",
                ));
            }
            (_, Some(b)) => b.validate()?,
            _ => {}
        }
        let gp = self.gp_config();
        invdyn_sogp::Sogp::new(gp.clone(), 3 * n, n).map_err(|e| bad(e.to_string()))?;
        invdyn_sogp::Spgp::new(gp, 3 * n, n).map_err(|e| bad(e.to_string()))?;
        // The asterisk lasts 16 strokes; every run is its first cycle, the training time
        // and one more cycle.
        let len = limits::trajectory("stroke_time", 16.0 * self.stroke_time)?;
        let train = limits::ticks("train_s", self.train_s, scale)?;
        let runs = if self.lwpr_alt.is_some() { 10 } else { 9 };
        let mut b = limits::Budget::default();
        b.add("every run's two cycles", runs, 2 * len)?;
        b.add("train_s", runs, train)?;
        Ok(b.total())
    }

    /// The GP configuration of the SOGP and SPGP runs.
    fn gp_config(&self) -> invdyn_sogp::GpConfig {
        invdyn_sogp::GpConfig {
            capacity: Some(self.capacity),
            hyper_trust: self.hyper_trust,
            ..invdyn_sogp::GpConfig::default()
        }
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

/// Ticks of training simulated between two advances of the progress display.
const PROGRESS_CHUNK: usize = 10_000;

/// Checks a chapter-5 definition whole, as [`run`] does before simulating anything.
pub fn check(text: &str, opts: &RunOptions) -> Result<(), ExperimentError> {
    prepare(text, opts).map(drop)
}

/// Runs a chapter-5 experiment from its TOML text.
pub fn run(text: &str, opts: &RunOptions) -> Result<Outcome, ExperimentError> {
    let wall = Instant::now();
    let (cfg, plant_model, scale, total_ticks) = prepare(text, opts)?;
    let progress = Progress::new(opts.progress, total_ticks, "ticks");
    let gravity = cfg.prior == "gravity";
    let n = plant_model.dof();
    let prior = prior_model(&plant_model, cfg.prior_error, gravity)?;
    let ct_model = prior_model(&plant_model, cfg.prior_error, false)?;
    let mut lwpr_cfg = lwpr_config("lwpr", &cfg.lwpr)?;
    // The asterisk around the tool position of `centre_q`, orientation held.
    let mut ws = Workspace::new(&plant_model);
    let centre = forward_kinematics(&plant_model, &mut ws, &cfg.centre_q)
        .map_err(ExperimentError::dynamics)?;
    let star = Asterisk {
        centre: centre.translation.vector,
        radius: cfg.radius,
        stroke_time: cfg.stroke_time,
        first_direction: 0.0,
        orientation: Some(centre.rotation),
    };
    let traj = to_joint_space(&plant_model, &star, &cfg.centre_q, &IkConversion::default())
        .map_err(ExperimentError::sim)?;
    resolve_lwpr_norm(&mut lwpr_cfg, &traj)?;
    // Thesis 5.3: the GPs' initial hyperparameters from a motor-babbling batch.
    let babbling = match (cfg.hyper_init, &cfg.babbling) {
        (HyperInit::Babbling, Some(b)) => Some(b.record(&plant_model, &traj)?),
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
    let gains = Gains::from_natural_frequency(n, cfg.omega, 1.0);
    // Torque gains of the feedforward laws: the same error dynamics per joint, scaled by
    // the joint's inertia at the centre (as in chapter 4).
    let torque_gains = torque_gains(&plant_model, &cfg.centre_q, cfg.omega, 1.0)?;
    let rbd_prior =
        RbdPrior::new(prior.clone(), Output::Torque).map_err(ExperimentError::control)?;
    let train_ticks = ((cfg.train_s / scale) / DT).round() as usize;

    let run_one = |law: Law, hz: Option<f64>| -> Result<Run, ExperimentError> {
        progress.message(&format!(
            "{law:?}{}",
            hz.map_or(String::new(), |h| format!(" learning at {h} Hz"))
        ));
        let g = if matches!(law, Law::ComputedTorque(_)) {
            gains.clone()
        } else {
            torque_gains.clone()
        };
        let config = ControllerConfig {
            period_s: DT,
            gains: g,
            fallback_gains: None,
            limits: vec![cfg.torque_limit; n],
            max_model_output: None,
            schedule: Schedule {
                update_hz: hz,
                // Chapter 5: one hyperparameter step every tick (a bounded work unit,
                // `learn_step_flops`).
                background_hz: None,
                envelope: Some(super::setup::training_envelope(&plant_model)),
                ..Schedule::default()
            },
        };
        let fallback: Box<dyn InverseModel> = Box::new(
            RbdModel::new(prior.clone(), Output::Torque).map_err(ExperimentError::control)?,
        );
        let ctl = Controller::new(config, law, Some(fallback), learning_clock())
            .map_err(ExperimentError::control)?;
        let pcfg = PlantConfig {
            coulomb: CoulombModel::default(),
            ..PlantConfig::default()
        };
        let mut plant = Plant::new(plant_model.clone(), pcfg).map_err(ExperimentError::sim)?;
        plant
            .reset(traj.sample(0).0, traj.sample(0).1)
            .map_err(ExperimentError::sim)?;
        let sensors = Sensors::new(&plant_model, DT, SensorConfig::default())
            .map_err(ExperimentError::sim)?;
        let mut lp = Loop::new(plant, sensors, ctl, &plant_model);
        let len = traj.len();
        let mut cycles = CycleErrors::new(len, n);
        let cycle = |lp: &mut Loop<'_>,
                     start: usize,
                     cycles: &mut CycleErrors|
         -> Result<(Vec<f64>, CycleTrace), ExperimentError> {
            let mut sq = vec![0.0; n];
            let mut trace = CycleTrace::new(len, n);
            let mut k = 0;
            lp.run(&traj, start, len, false, |_, qd, q, _| {
                for i in 0..n {
                    sq[i] += (qd[i] - q[i]).powi(2);
                }
                if let Some(slot) = trace.slot(start + k) {
                    trace.set_joints(slot, qd, q);
                }
                cycles.push(qd, q);
                k += 1;
            })?;
            Ok((per_joint_deg(&sq, len), trace))
        };
        let (first, first_trace) = cycle(&mut lp, 0, &mut cycles)?;
        progress.inc(len as u64);
        // Training in chunks, for the progress display (the same ticks as in one go).
        let mut done = 0;
        while done < train_ticks {
            let k = PROGRESS_CHUNK.min(train_ticks - done);
            lp.run(&traj, len + done, k, false, |_, qd, q, _| {
                cycles.push(qd, q)
            })?;
            done += k;
            progress.inc(k as u64);
        }
        let (last, last_trace) = cycle(&mut lp, (len + train_ticks) % len, &mut cycles)?;
        progress.inc(len as u64);
        Ok(Run {
            first,
            last,
            first_trace,
            last_trace,
            cycles,
            ticks: (lp.controller.report(), lp.controller.wall_report()),
        })
    };

    let lwpr_with = |c: &LwprConfig, with_prior: bool| -> Result<Law, ExperimentError> {
        let mut l = Lwpr::new(c.clone(), 3 * n, n).map_err(ExperimentError::learner)?;
        if with_prior {
            l.set_shared_prior(lwpr_prior(&rbd_prior));
        }
        Ok(Law::Feedforward(Box::new(LwprModel::new(l))))
    };
    let lwpr = |with_prior: bool| lwpr_with(&lwpr_cfg, with_prior);
    let gp_cfg = cfg.gp_config();
    let sogp = |with_prior: bool| -> Result<Law, ExperimentError> {
        let mut s =
            invdyn_sogp::Sogp::new(gp_cfg.clone(), 3 * n, n).map_err(ExperimentError::learner)?;
        if with_prior {
            s.set_prior(Some(gp_prior(&rbd_prior)));
        }
        if let Some((bx, by)) = &babbling {
            s.initialise_hyperparameters(bx, by)
                .map_err(ExperimentError::learner)?;
        }
        Ok(Law::Feedforward(Box::new(SogpModel::new(s))))
    };
    let spgp = |with_prior: bool| -> Result<Law, ExperimentError> {
        let mut s =
            invdyn_sogp::Spgp::new(gp_cfg.clone(), 3 * n, n).map_err(ExperimentError::learner)?;
        if with_prior {
            s.set_prior(Some(gp_prior(&rbd_prior)));
        }
        if let Some((bx, by)) = &babbling {
            s.initialise_hyperparameters(bx, by)
                .map_err(ExperimentError::learner)?;
        }
        Ok(Law::Feedforward(Box::new(SpgpModel::new(s))))
    };
    let ct = run_one(
        Law::ComputedTorque(Box::new(
            RbdModel::new(ct_model, Output::Torque).map_err(ExperimentError::control)?,
        )),
        None,
    )?;
    let l = run_one(lwpr(true)?, Some(cfg.lwpr_hz))?;
    let l_full = run_one(lwpr(true)?, Some(1000.0))?;
    let sp = run_one(spgp(true)?, Some(cfg.gp_hz))?;
    let sp_full = run_one(spgp(true)?, Some(1000.0))?;
    let so = run_one(sogp(true)?, Some(cfg.gp_hz))?;
    let so_full = run_one(sogp(true)?, Some(1000.0))?;
    let l_none = run_one(lwpr(false)?, Some(cfg.lwpr_hz))?;
    let l_alt = match &lwpr_alt_cfg {
        Some(c) => Some(run_one(lwpr_with(c, true)?, Some(cfg.lwpr_hz))?),
        None => None,
    };
    let so_none = run_one(sogp(false)?, Some(cfg.gp_hz))?;

    let t = cfg.train_s;
    let (thesis, caption): (Vec<[f64; 7]>, &str) = if gravity {
        (
            vec![
                [2.57, 4.78, 3.62, 0.95, 0.80, 0.75, 2.25],
                [0.80, 0.95, 0.80, 0.22, 0.41, 0.44, 0.60],
                [0.48, 6.66, 5.29, 0.05, 0.12, 0.27, 2.15],
                [0.75, 0.84, 0.75, 0.25, 0.30, 0.40, 0.55],
                [0.50, 6.75, 5.43, 0.10, 0.14, 0.30, 2.20],
                [0.77, 0.83, 0.76, 0.25, 0.32, 0.39, 0.55],
            ],
            "Table 5.2: RMS tracking error with partial knowledge (gravity prior) (deg)",
        )
    } else {
        (
            vec![
                [1.25, 2.26, 1.74, 0.65, 0.75, 0.80, 1.24],
                [0.75, 0.94, 0.82, 0.25, 0.38, 0.45, 0.60],
                [1.10, 1.75, 1.55, 0.60, 0.68, 0.75, 1.07],
                [0.70, 0.85, 0.78, 0.22, 0.32, 0.45, 0.55],
                [1.21, 1.88, 1.60, 0.63, 0.70, 0.82, 1.14],
                [0.72, 0.84, 0.80, 0.22, 0.32, 0.47, 0.56],
            ],
            "Table 5.1: RMS tracking error with full knowledge (RBD prior) (deg)",
        )
    };
    let with_avg = |v: &[f64]| -> Vec<Option<f64>> {
        let mut o: Vec<Option<f64>> = v.iter().map(|x| Some(*x)).collect();
        o.push(Some(v.iter().sum::<f64>() / v.len() as f64));
        o
    };
    let row = |label: String, v: &[f64], th: Option<&[f64; 7]>| Row {
        label,
        ours: with_avg(v),
        thesis: th.map_or(vec![None; 7], |t| t.iter().map(|x| Some(*x)).collect()),
        sd: Vec::new(),
    };
    let lh = cfg.lwpr_hz;
    let gh = cfg.gp_hz;
    let hi = cfg.hyper_init.label();
    let mut rows = vec![
        row("CT (erroneous model)".into(), &ct.last, None),
        row(
            format!("LWPR, Initial ({lh} Hz)"),
            &l.first,
            Some(&thesis[0]),
        ),
        row(format!("LWPR, {t}s ({lh} Hz)"), &l.last, Some(&thesis[1])),
        row(
            format!("SPGP, Initial ({gh} Hz, {hi})"),
            &sp.first,
            Some(&thesis[2]),
        ),
        row(
            format!("SPGP, {t}s ({gh} Hz, {hi})"),
            &sp.last,
            Some(&thesis[3]),
        ),
        row(
            format!("SOGP, Initial ({gh} Hz, {hi})"),
            &so.first,
            Some(&thesis[4]),
        ),
        row(
            format!("SOGP, {t}s ({gh} Hz, {hi})"),
            &so.last,
            Some(&thesis[5]),
        ),
        row(format!("LWPR, {t}s (1 kHz)"), &l_full.last, None),
        row(format!("SPGP, {t}s (1 kHz, {hi})"), &sp_full.last, None),
        row(format!("SOGP, {t}s (1 kHz, {hi})"), &so_full.last, None),
        row("LWPR, no prior, Initial".into(), &l_none.first, None),
        row(
            format!("SOGP, no prior, Initial ({hi})"),
            &so_none.first,
            None,
        ),
    ];
    // Signals: the cycle behind every row, and the per-cycle errors of every run.
    let mut behind_rows = vec![
        &ct.last_trace,
        &l.first_trace,
        &l.last_trace,
        &sp.first_trace,
        &sp.last_trace,
        &so.first_trace,
        &so.last_trace,
        &l_full.last_trace,
        &sp_full.last_trace,
        &so_full.last_trace,
        &l_none.first_trace,
        &so_none.first_trace,
    ];
    if let Some(a) = &l_alt {
        rows.push(row(
            format!("LWPR (alt), Initial ({lh} Hz)"),
            &a.first,
            None,
        ));
        rows.push(row(format!("LWPR (alt), {t}s ({lh} Hz)"), &a.last, None));
        behind_rows.push(&a.first_trace);
        behind_rows.push(&a.last_trace);
    }
    let kept: Vec<(String, CycleTrace)> = rows
        .iter()
        .zip(behind_rows)
        .map(|(r, t)| (r.label.clone(), t.clone()))
        .collect();
    let mut signals = trace_signals(&kept, DT);
    let mut runs = vec![
        ("CT (erroneous model)".to_string(), &ct),
        (format!("LWPR ({lh} Hz)"), &l),
        ("LWPR (1 kHz)".to_string(), &l_full),
        (format!("SPGP ({gh} Hz)"), &sp),
        ("SPGP (1 kHz)".to_string(), &sp_full),
        (format!("SOGP ({gh} Hz)"), &so),
        ("SOGP (1 kHz)".to_string(), &so_full),
        (format!("LWPR, no prior ({lh} Hz)"), &l_none),
        (format!("SOGP, no prior ({gh} Hz)"), &so_none),
    ];
    if let Some(a) = &l_alt {
        runs.push((format!("LWPR (alt) ({lh} Hz)"), a));
    }
    // Per-run tick statistics: deterministic (cost clock) in `ticks`, wall-clock under
    // `timing`.
    let mut ticks = serde_json::Map::new();
    let mut wall_ticks = serde_json::Map::new();
    for (name, r) in runs {
        signals.insert(format!("cycles/{name}"), r.cycles.to_json());
        ticks.insert(name.clone(), json!(r.ticks.0));
        wall_ticks.insert(name, json!(r.ticks.1));
    }
    let table = Table {
        caption: caption.into(),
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
            cfg.prior_error * 100.0
        ),
        format!(
            "asterisk: rays of {} m, strokes of {} s, around the tool position at centre_q; learners as feedforward u = PD + f(x_d), learning throughout",
            cfg.radius, cfg.stroke_time
        ),
    ];
    if l_alt.is_some() {
        notes.push(
            "LWPR (alt): the [lwpr_alt] settings (shipped: inputs divided by the desired trajectory's standard deviations, init_D = 5); with the thesis' init_D = 0.05 on raw inputs every receptive field spans most of the trajectory (qdd dominates the distance), so its linear models are used far from their centres".into(),
        );
    }
    if let Some(r) = cfg.hyper_trust {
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
    let summary = json!({
        "experiment": cfg.name,
        "seed": opts.seed,
        "quick": opts.quick,
        "settings": serde_json::to_value(&cfg).map_err(ExperimentError::io)?,
        "table": table,
        "not_reproduced": table.disagreements(),
        "notes": notes,
        "signals": signals,
        "ticks": ticks,
        "timing": { "wall_s": wall.elapsed().as_secs_f64(), "ticks": wall_ticks },
    });
    Ok(Outcome {
        table,
        summary,
        log_path: None,
    })
}
