//! Figure 5.8 of the thesis: the wall-clock time of one prediction of LWPR, SPGP and SOGP
//! (`M = 35` pseudo-inputs / basis vectors) against the number of training points each
//! has processed (2k, 4k, ..., 14k), "from data of these runs" (thesis 5.3.2).
//!
//! # Method
//!
//! 1. **Data.** One closed loop of chapter 5 ([`super::ch5`]): the PUMA 560 with Coulomb
//!    and viscous friction tracks the asterisk under PD + feedforward with the rigid-body
//!    model carrying `model.error` on every inertial and friction parameter, i.e. the
//!    controller a learner with the RBD prior starts as. The loop runs at 1 kHz; every
//!    `1000 / sample_hz`-th tick gives one training point `([q, qd, qdd], u)` exactly as
//!    the controller queues it (measured state, applied torque). At the default 100 Hz
//!    (the thesis' GP update rate: its 150 s of operation are 15,000 points) 14k points
//!    are 140 s of motion. One further cycle of the asterisk supplies `queries` held-out
//!    points, evenly spaced in time.
//! 2. **Learning.** The same stream feeds all three learners, built as chapter 5 builds
//!    them (LWPR from the `[lwpr]` table, SPGP and SOGP with `GpConfig` defaults and
//!    capacity `capacity`, each with the prior `prior`), through the controller's
//!    [`InverseModel`] wrappers: one `update` per point, and for the GPs one background
//!    step (one NCG evaluation of one output, round robin) every `learn_every` points,
//!    which is chapter 5's 1 Hz background work at 100 Hz updates. SPGP here is the
//!    incremental FITC of `invdyn-sogp` (its first `M` novel points become pseudo-inputs,
//!    later points are absorbed in `O(M^2)`, re-optimisation of pseudo-inputs and
//!    hyperparameters runs on its buffer of recent points), not a batch refit.
//! 3. **Measurement.** At every checkpoint each model is cloned and the clone is timed
//!    through [`InverseModel::predict`], the call the controller makes every tick: the
//!    predictive mean only, with the prior (LWPR's `query`, Algorithm 4, which may add
//!    receptive fields where none covers a query; the GPs' `m(x) + k^T alpha`, which
//!    evaluates the RBD prior every time). An untimed first pass over the held-out points
//!    gives the held-out nMSE (and lets LWPR's clone create its query-time receptive
//!    fields); then `rounds` passes over the points, interleaved over the learners, time
//!    every call on its own ([`Instant`], inputs and outputs through [`black_box`]). A
//!    cell of the table is the mean over the points of each point's fastest call, in
//!    microseconds: on a shared machine other processes only ever add time (a preempted
//!    call costs milliseconds), and the fastest of several calls at the same point is the
//!    best estimate of its cost. Each cell includes one clock read (`timing.clock_ns`,
//!    tens of nanoseconds). The mean over points of each point's median call, and the
//!    mean of every pass, are kept under `timing`. The trained models are never touched
//!    by the measurement.
//!
//! # Outputs: what is deterministic
//!
//! Everything in the summary except `timing` and `signals` is a deterministic function
//! of the configuration and the seed (tests compare two runs with those two removed):
//!
//! * `table` (the summary's): model sizes and held-out nMSE per checkpoint — LWPR's
//!   receptive fields (all outputs), SPGP's pseudo-inputs and SOGP's basis vectors (mean
//!   per output, at most `capacity`), the nMSE of each learner and of the prior alone;
//!   `checkpoints`: per checkpoint the same and the hyperparameter-learning counters.
//! * `timing`: `wall_s`; `table`, the wall-clock table, which is also [`Outcome::table`]
//!   (what `invdyn run` prints); `median_us` (mean over points of the median call) and
//!   `passes_us` (the mean call of every pass), per learner and checkpoint; `clock_ns`;
//!   `prior_us` (the prior alone at the same points); `claims` and `not_reproduced` (the
//!   verdict on Figure 5.8's qualitative claims, which depends on the clock) and `notes`.
//! * `signals`: `prediction_time/points` `(K,)` and `prediction_time/<learner>` `(K,)`
//!   microseconds (`LWPR`, `SPGP`, `SOGP`) for plotting. **In this experiment the signals
//!   are wall-clock figures**, the one exception to the rule of the summary.
//!
//! The thesis gives Figure 5.8 only as a plot, so every `thesis` cell is `None`; its
//! claims (LWPR lowest and roughly constant, SOGP below SPGP, SPGP growing with the data)
//! are checked in `timing.claims`, and printed on stderr when progress is shown.
//! `--seeds K` runs parallel copies that disturb each other's clocks (and the harness then
//! replaces the summary's `table` with the mean timing table); use one seed.
//!
//! `--quick` divides the checkpoints and the passes (at least 3) by `quick_divisor`.

use std::hint::black_box;
use std::time::Instant;

use invdyn_controller::{
    InverseModel, LwprModel, Output, RbdModel, RbdPrior, SogpModel, SpgpModel, gp_prior, lwpr_prior,
};
use invdyn_dynamics::Model;
use invdyn_lwpr::{Lwpr, LwprConfig};
use serde::{Deserialize, Serialize};
use serde_json::{Value, json};

use super::ch5::{DT, asterisk_rig, prior_model};
use super::definition::{AsteriskSection, Gains as GainsSection, Kind, ModelSection, gp_section};
use super::hyper_init::HyperInit;
use super::plan::{ControllerSpec, Law, Phase, Prior, Record, RunSpec};
use super::progress::Progress;
use super::rig::Rig;
use super::run_log::{LogSettings, Series};
use super::runner::{self, RunRecord};
use super::setup::{check_lwpr, resolve_lwpr_norm};
use super::{ExperimentError, Outcome, Row, RunOptions, Table, limits};

/// The learners, in table order.
const LEARNERS: [&str; 3] = ["LWPR", "SPGP", "SOGP"];

/// The TOML definition of the prediction-time experiment
/// (`experiments/ch5-prediction-time.toml`).
///
/// Validated whole before anything is simulated, against the limits of
/// [`super::limits`] (`MAX_TRAINING_POINTS`, `MAX_QUERIES`, `MAX_ROUNDS`,
/// `MAX_GP_CAPACITY`, `MAX_SIMULATED_TICKS`).
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TimingConfig {
    /// Always `prediction-time` (it selects this runner).
    pub kind: Kind,
    /// Experiment name.
    pub name: String,
    /// Robot (a shipped model name).
    pub robot: String,
    /// `--quick` divides the checkpoints and `measure.rounds` (at least 3) by this (at
    /// least 1).
    pub quick_divisor: f64,
    /// `error`: the relative error of every inertial and friction parameter of the
    /// feedforward model of the data run and of the learners' prior; `prior`: the
    /// learners' prior, `full`, `gravity` or `none`.
    pub model: ModelSection,
    /// The asterisk of the data run (as chapter 5).
    pub trajectory: AsteriskSection,
    /// Error dynamics of the data run's PD part and its torque limit (`limit` required).
    pub gains: GainsSection,
    /// What is measured, and when.
    pub measure: Measure,
    /// The GP learners' settings (`GpConfig` keys; `capacity` required: `M`, the basis
    /// vectors of the SOGP and pseudo-inputs of the SPGP).
    pub gp: toml::Value,
    /// LWPR parameters (as chapter 5).
    pub lwpr: toml::Value,
}

/// The prediction-time experiment's `[measure]`.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Measure {
    /// Training points processed at which predictions are timed, strictly increasing.
    pub checkpoints: Vec<usize>,
    /// Rate at which ticks of the 1 kHz loop become training points, Hz; must divide
    /// 1000.
    pub sample_hz: f64,
    /// One GP background step every this many training points (0: none).
    pub learn_every: usize,
    /// Held-out query points at which predictions are timed and scored.
    pub queries: usize,
    /// Timed passes over the held-out points per learner and checkpoint (the table shows
    /// the mean over the points of each one's fastest call).
    pub rounds: usize,
}

fn bad(msg: impl Into<String>) -> ExperimentError {
    ExperimentError::Config(msg.into())
}

impl TimingConfig {
    /// Checks the values that do not need the robot; returns the ticks per training
    /// point.
    fn validate(&self) -> Result<usize, ExperimentError> {
        let positive = |key: &str, v: f64| -> Result<(), ExperimentError> {
            if v > 0.0 && v.is_finite() {
                Ok(())
            } else {
                Err(bad(format!("`{key}` must be positive and finite, got {v}")))
            }
        };
        if self.kind != Kind::PredictionTime {
            return Err(bad(format!(
                "kind `{}` is not `prediction-time`",
                self.kind.as_str()
            )));
        }
        if !(self.quick_divisor >= 1.0 && self.quick_divisor.is_finite()) {
            return Err(bad(format!(
                "`quick_divisor` must be at least 1, got {}",
                self.quick_divisor
            )));
        }
        let m = &self.measure;
        if m.checkpoints.is_empty() {
            return Err(bad("`measure.checkpoints` must not be empty"));
        }
        if m.checkpoints[0] == 0 || m.checkpoints.windows(2).any(|w| w[1] <= w[0]) {
            return Err(bad(format!(
                "`measure.checkpoints` must be positive and strictly increasing, got {:?}",
                m.checkpoints
            )));
        }
        positive("measure.sample_hz", m.sample_hz)?;
        let every = 1.0 / (m.sample_hz * DT);
        if every < 1.0 || (every - every.round()).abs() > 1e-9 {
            return Err(bad(format!(
                "`measure.sample_hz` must divide the 1000 Hz loop rate, got {}",
                m.sample_hz
            )));
        }
        self.model.validate()?;
        self.gains.validate(true)?;
        let prior = self.model.prior.as_deref().unwrap_or("");
        if !matches!(prior, "full" | "gravity" | "none") {
            return Err(bad(format!(
                "`model.prior` must be `full`, `gravity` or `none`, got `{prior}`"
            )));
        }
        let capacity = self.gp_config()?.capacity.unwrap_or(0);
        for (key, v) in [
            ("gp.capacity", capacity),
            ("measure.queries", m.queries),
            ("measure.rounds", m.rounds),
        ] {
            if v == 0 {
                return Err(bad(format!("`{key}` must be at least 1")));
            }
        }
        limits::gp_capacity("gp.capacity", capacity)?;
        limits::count(
            "measure.queries",
            m.queries,
            limits::MAX_QUERIES,
            "MAX_QUERIES",
        )?;
        limits::count("measure.rounds", m.rounds, limits::MAX_ROUNDS, "MAX_ROUNDS")?;
        let last = m.checkpoints[m.checkpoints.len() - 1];
        if last > limits::MAX_TRAINING_POINTS {
            return Err(bad(format!(
                "`measure.checkpoints` ends at {last} training points, more than \
                 MAX_TRAINING_POINTS = {}",
                limits::MAX_TRAINING_POINTS
            )));
        }
        let every = every.round() as usize;
        // The data run: `last * every` ticks of training data, then one asterisk cycle of
        // held-out points.
        let cycle =
            limits::trajectory("trajectory.stroke_time", 16.0 * self.trajectory.stroke_time)?;
        if m.queries as u64 > cycle {
            return Err(bad(format!(
                "`measure.queries` = {} is more than the {cycle} ticks of one asterisk cycle \
                 they are taken from",
                m.queries
            )));
        }
        let mut b = limits::Budget::default();
        b.add(
            "measure.checkpoints x (1000 / measure.sample_hz)",
            last as u64,
            every as u64,
        )?;
        b.add("the held-out cycle", 1, cycle)?;
        Ok(every)
    }

    /// The GP settings (`[gp]`).
    fn gp_config(&self) -> Result<invdyn_sogp::GpConfig, ExperimentError> {
        let (gp, hyper_init) = gp_section(Some(&self.gp))?;
        if hyper_init != HyperInit::default() {
            return Err(bad("`gp.hyper_init`: this experiment starts from the data"));
        }
        Ok(gp)
    }

    /// The learners' prior (validated).
    fn prior(&self) -> &str {
        self.model.prior.as_deref().unwrap_or("none")
    }

    /// The checkpoints of this run (divided by `quick_divisor` in quick mode).
    fn checkpoints(&self, quick: bool) -> Result<Vec<usize>, ExperimentError> {
        if !quick {
            return Ok(self.measure.checkpoints.clone());
        }
        let c: Vec<usize> = self
            .measure
            .checkpoints
            .iter()
            .map(|&c| ((c as f64 / self.quick_divisor).round() as usize).max(1))
            .collect();
        if c.windows(2).any(|w| w[1] <= w[0]) {
            return Err(bad(format!(
                "`quick_divisor` {} makes the checkpoints collide: {c:?}",
                self.quick_divisor
            )));
        }
        Ok(c)
    }
}

/// Column label of a checkpoint: `2k`, `0.5k`, ...
fn label(points: usize) -> String {
    format!("{}k", points as f64 / 1000.0)
}

/// Training points and held-out points of the data run, row-major.
struct Data {
    /// The desired trajectory (it resolves LWPR's `norm_in = "std"`, as in chapter 5).
    desired: invdyn_sim::trajectory::JointTrajectory,
    x: Vec<f64>,
    y: Vec<f64>,
    test_x: Vec<f64>,
    test_y: Vec<f64>,
}

/// Mean over outputs of the squared error over the held-out points divided by the
/// variance of the targets.
fn nmse(pred: &[f64], target: &[f64], n: usize) -> f64 {
    let k = target.len() / n;
    let mut total = 0.0;
    for j in 0..n {
        let mean = (0..k).map(|i| target[i * n + j]).sum::<f64>() / k as f64;
        let var = (0..k)
            .map(|i| (target[i * n + j] - mean).powi(2))
            .sum::<f64>()
            / k as f64;
        let mse = (0..k)
            .map(|i| (pred[i * n + j] - target[i * n + j]).powi(2))
            .sum::<f64>()
            / k as f64;
        total += mse / if var > 0.0 { var } else { 1.0 };
    }
    total / n as f64
}

/// Predictions of `model` at every held-out point (untimed).
fn predict_all(
    model: &mut dyn InverseModel,
    xs: &[f64],
    n: usize,
) -> Result<Vec<f64>, ExperimentError> {
    let k = xs.len() / (3 * n);
    let mut out = vec![0.0; k * n];
    for i in 0..k {
        model
            .predict(
                &xs[i * 3 * n..(i + 1) * 3 * n],
                &mut out[i * n..(i + 1) * n],
            )
            .map_err(ExperimentError::control)?;
    }
    Ok(out)
}

/// One timed pass over the held-out points: the time of each call, microseconds, into
/// `us`.
fn time_pass(
    model: &mut dyn InverseModel,
    xs: &[f64],
    n: usize,
    us: &mut Vec<f64>,
) -> Result<(), ExperimentError> {
    let mut y = vec![0.0; n];
    us.clear();
    for x in xs.chunks_exact(3 * n) {
        let t0 = Instant::now();
        model
            .predict(black_box(x), black_box(&mut y))
            .map_err(ExperimentError::control)?;
        let dt = t0.elapsed();
        black_box(&y);
        us.push(dt.as_secs_f64() * 1e6);
    }
    Ok(())
}

/// Per learner and checkpoint: every call of every pass, `calls[pass][point]`, us.
struct Calls(Vec<Vec<f64>>);

impl Calls {
    /// Mean over the points of `pick` of each point's calls.
    fn per_point(&self, pick: fn(&[f64]) -> f64) -> f64 {
        let q = self.0.first().map_or(0, Vec::len);
        let mut col = Vec::with_capacity(self.0.len());
        let mut total = 0.0;
        for i in 0..q {
            col.clear();
            col.extend(self.0.iter().map(|p| p[i]));
            total += pick(&col);
        }
        total / q.max(1) as f64
    }
    /// The mean call of every pass.
    fn passes(&self) -> Vec<f64> {
        self.0
            .iter()
            .map(|p| p.iter().sum::<f64>() / p.len().max(1) as f64)
            .collect()
    }
}

/// The least time between two clock reads, ns.
fn clock_ns() -> f64 {
    (0..1000)
        .map(|_| {
            let t0 = Instant::now();
            black_box(t0.elapsed()).as_secs_f64() * 1e9
        })
        .fold(f64::INFINITY, f64::min)
}

fn fastest(v: &[f64]) -> f64 {
    v.iter().copied().fold(f64::INFINITY, f64::min)
}

fn median(v: &[f64]) -> f64 {
    let mut s = v.to_vec();
    s.sort_by(f64::total_cmp);
    let m = s.len() / 2;
    if s.len() % 2 == 1 {
        s[m]
    } else {
        0.5 * (s[m - 1] + s[m])
    }
}

/// Runs the closed loop (PD + feedforward with the erroneous model, learning nothing)
/// through [`super::runner`] and collects the training stream and the held-out points.
fn collect(
    cfg: &TimingConfig,
    plant_model: &Model,
    ff_model: &Model,
    points: usize,
    every: usize,
    progress: &Progress,
    log: Option<LogSettings>,
) -> Result<(Data, RunRecord), ExperimentError> {
    let n = plant_model.dof();
    let traj = cfg.trajectory.tabulate(plant_model)?;
    let train_ticks = points * every;
    let cycle = traj.len();
    // The learners' inputs: the measured state and acceleration (the rig's default).
    let rig = Rig {
        progress: progress.clone(),
        log,
        ..asterisk_rig(
            plant_model,
            ff_model.clone(),
            traj.clone(),
            &cfg.trajectory,
            &cfg.gains,
        )?
    };
    let spec = RunSpec::new(
        "data run",
        ControllerSpec::new(Law::Feedforward).with_fallback(Some(Prior::Rbd)),
        vec![
            Phase::ticks(0, train_ticks + cycle)
                .learning(false)
                .recording(Record {
                    samples: true,
                    ..Record::default()
                }),
        ],
    );
    let mut record = runner::run(&rig, &spec, 0)?;
    let (xs, ys) = record.phases[0]
        .samples
        .take()
        .ok_or_else(|| bad("the data run kept no samples"))?;
    let mut data = Data {
        desired: traj,
        x: Vec::with_capacity(points * 3 * n),
        y: Vec::with_capacity(points * n),
        test_x: Vec::with_capacity(cfg.measure.queries * 3 * n),
        test_y: Vec::with_capacity(cfg.measure.queries * n),
    };
    // Training points every `every` ticks; held-out points: `queries` evenly spaced over
    // the cycle after the training data.
    for k in (0..train_ticks).step_by(every) {
        data.x.extend_from_slice(&xs[k]);
        data.y.extend_from_slice(&ys[k]);
    }
    for i in 0..cfg.measure.queries {
        let k = train_ticks + i * cycle / cfg.measure.queries;
        data.test_x.extend_from_slice(&xs[k]);
        data.test_y.extend_from_slice(&ys[k]);
    }
    Ok((data, record))
}

/// Deterministic state of the three learners at one checkpoint.
struct Sizes {
    lwpr_rfs: usize,
    spgp_m: f64,
    sogp_m: f64,
    nmse: [f64; 3],
    detail: Value,
}

/// What [`prepare`] checked: the definition, the ticks per training point, the
/// checkpoints and passes in force, the robot and the LWPR configuration.
struct Prepared {
    cfg: TimingConfig,
    every: usize,
    checkpoints: Vec<usize>,
    rounds: usize,
    plant_model: Model,
    lwpr_cfg: LwprConfig,
}

/// Parses and validates the definition whole (every learner built once) before anything
/// is simulated.
fn prepare(text: &str, opts: &RunOptions) -> Result<Prepared, ExperimentError> {
    let cfg: TimingConfig = toml::from_str(text).map_err(|e| bad(e.to_string()))?;
    let every = cfg.validate()?;
    let checkpoints = cfg.checkpoints(opts.quick)?;
    let rounds = if opts.quick {
        ((cfg.measure.rounds as f64 / cfg.quick_divisor).ceil() as usize).max(3)
    } else {
        cfg.measure.rounds
    };
    let plant_model = Model::load(&cfg.robot).map_err(ExperimentError::dynamics)?;
    let n = plant_model.dof();
    cfg.trajectory.validate(n, &cfg.robot)?;
    let lwpr_text = toml::to_string(&cfg.lwpr).map_err(|e| bad(format!("[lwpr]: {e}")))?;
    let lwpr_cfg =
        LwprConfig::from_toml_str(&lwpr_text).map_err(|e| bad(format!("[lwpr]: {e}")))?;
    check_lwpr("[lwpr]", &lwpr_cfg, 3 * n, n)?;
    let probe = invdyn_sogp::GpConfig {
        seed: opts.seed,
        ..cfg.gp_config()?
    };
    invdyn_sogp::Spgp::new(probe.clone(), 3 * n, n).map_err(|e| bad(format!("gp: {e}")))?;
    invdyn_sogp::Sogp::new(probe, 3 * n, n).map_err(|e| bad(format!("gp: {e}")))?;
    Ok(Prepared {
        cfg,
        every,
        checkpoints,
        rounds,
        plant_model,
        lwpr_cfg,
    })
}

/// Checks the definition whole, as [`run`] does before simulating anything.
pub fn check(text: &str, opts: &RunOptions) -> Result<(), ExperimentError> {
    prepare(text, opts).map(drop)
}

/// Runs the prediction-time experiment from its TOML text.
pub fn run(text: &str, opts: &RunOptions) -> Result<Outcome, ExperimentError> {
    let wall = Instant::now();
    let Prepared {
        cfg,
        every,
        checkpoints,
        rounds,
        plant_model,
        mut lwpr_cfg,
    } = prepare(text, opts)?;
    let n = plant_model.dof();
    let ff_model = prior_model(&plant_model, cfg.model.error, false)?;
    let prior = match cfg.prior() {
        "full" => Some(ff_model.clone()),
        "gravity" => Some(prior_model(&plant_model, cfg.model.error, true)?),
        _ => None,
    };
    let last = *checkpoints.last().unwrap_or(&0);
    // Progress: the data run's ticks, then every training point.
    let cycle_ticks = (16.0 * cfg.trajectory.stroke_time / DT).round() as u64;
    let progress = Progress::from_options(
        opts,
        last as u64 * every as u64 + cycle_ticks + last as u64,
        "steps",
    );
    progress.message("simulating the asterisk");
    let (data, data_run) = collect(
        &cfg,
        &plant_model,
        &ff_model,
        last,
        every,
        &progress,
        opts.out.as_ref().map(|_| LogSettings::default()),
    )?;
    resolve_lwpr_norm(&mut lwpr_cfg, &data.desired)?;

    // The learners, as chapter 5 builds them.
    let rbd_prior = prior
        .as_ref()
        .map(|p| RbdPrior::new(p.clone(), Output::Torque))
        .transpose()
        .map_err(ExperimentError::control)?;
    let mut l = Lwpr::new(lwpr_cfg, 3 * n, n).map_err(ExperimentError::learner)?;
    let gp_cfg = invdyn_sogp::GpConfig {
        seed: opts.seed,
        ..cfg.gp_config()?
    };
    let capacity = gp_cfg.capacity.unwrap_or_default();
    let mut sp =
        invdyn_sogp::Spgp::new(gp_cfg.clone(), 3 * n, n).map_err(ExperimentError::learner)?;
    let mut so = invdyn_sogp::Sogp::new(gp_cfg, 3 * n, n).map_err(ExperimentError::learner)?;
    if let Some(p) = &rbd_prior {
        l.set_shared_prior(lwpr_prior(p));
        sp.set_prior(Some(gp_prior(p)));
        so.set_prior(Some(gp_prior(p)));
    }
    let mut lwpr = LwprModel::new(l);
    let mut spgp = SpgpModel::new(sp);
    let mut sogp = SogpModel::new(so);
    let prior_nmse = match &prior {
        Some(p) => {
            let mut m =
                RbdModel::new(p.clone(), Output::Torque).map_err(ExperimentError::control)?;
            Some(nmse(
                &predict_all(&mut m, &data.test_x, n)?,
                &data.test_y,
                n,
            ))
        }
        None => None,
    };

    let k = checkpoints.len();
    let mut sizes: Vec<Sizes> = Vec::with_capacity(k);
    // calls[learner][checkpoint]
    let mut calls: Vec<Vec<Calls>> = (0..3).map(|_| Vec::with_capacity(k)).collect();
    let mut pass = Vec::with_capacity(cfg.measure.queries);
    let mut next = 0usize;
    for i in 0..last {
        let x = &data.x[i * 3 * n..(i + 1) * 3 * n];
        let y = &data.y[i * n..(i + 1) * n];
        lwpr.update(x, y).map_err(ExperimentError::control)?;
        spgp.update(x, y).map_err(ExperimentError::control)?;
        sogp.update(x, y).map_err(ExperimentError::control)?;
        if cfg.measure.learn_every > 0 && (i + 1).is_multiple_of(cfg.measure.learn_every) {
            spgp.background_step().map_err(ExperimentError::control)?;
            sogp.background_step().map_err(ExperimentError::control)?;
        }
        progress.inc(1);
        if i + 1 != checkpoints[next] {
            continue;
        }
        progress.message(&format!("timing predictions at {} points", i + 1));
        // Clones: the measurement must not change the trained models.
        let mut models: [Box<dyn InverseModel>; 3] = [
            Box::new(LwprModel::new(lwpr.lwpr().clone())),
            Box::new(SpgpModel::new(spgp.spgp().clone())),
            Box::new(SogpModel::new(sogp.sogp().clone())),
        ];
        let mut scores = [0.0; 3];
        for (s, m) in scores.iter_mut().zip(models.iter_mut()) {
            *s = nmse(&predict_all(m.as_mut(), &data.test_x, n)?, &data.test_y, n);
        }
        for c in calls.iter_mut() {
            c.push(Calls(Vec::with_capacity(rounds)));
        }
        for _ in 0..rounds {
            for (c, m) in calls.iter_mut().zip(models.iter_mut()) {
                time_pass(m.as_mut(), &data.test_x, n, &mut pass)?;
                c[next].0.push(pass.clone());
            }
        }
        let sp_stats = spgp.spgp().stats();
        let so_stats = sogp.sogp().stats();
        let mean = |v: Vec<usize>| v.iter().sum::<usize>() as f64 / v.len().max(1) as f64;
        let lw = lwpr.lwpr();
        sizes.push(Sizes {
            lwpr_rfs: lw.total_rfs(),
            spgp_m: mean(sp_stats.outputs.iter().map(|o| o.pseudo_inputs).collect()),
            sogp_m: mean(so_stats.outputs.iter().map(|o| o.basis_vectors).collect()),
            nmse: scores,
            detail: json!({
                "points": i + 1,
                "lwpr": {
                    "rfs_per_output": lw.rfs_per_output(),
                    "nmse": scores[0],
                },
                "spgp": {
                    "pseudo_inputs": sp_stats.outputs.iter().map(|o| o.pseudo_inputs).collect::<Vec<_>>(),
                    "learning_runs": sp_stats.outputs.iter().map(|o| o.learning_runs).sum::<u64>(),
                    "swaps": sp_stats.outputs.iter().map(|o| o.swaps).sum::<u64>(),
                    "nmse": scores[1],
                },
                "sogp": {
                    "basis_vectors": so_stats.outputs.iter().map(|o| o.basis_vectors).collect::<Vec<_>>(),
                    "learning_runs": so_stats.outputs.iter().map(|o| o.learning_runs).sum::<u64>(),
                    "swaps": so_stats.outputs.iter().map(|o| o.counters.swaps).sum::<u64>(),
                    "nmse": scores[2],
                },
            }),
        });
        next += 1;
        if next == k {
            break;
        }
    }
    // The prior alone at the same points (the GPs evaluate it in every prediction).
    let prior_us = match &prior {
        Some(p) => {
            let mut m =
                RbdModel::new(p.clone(), Output::Torque).map_err(ExperimentError::control)?;
            let mut c = Calls(Vec::with_capacity(rounds));
            for _ in 0..rounds {
                time_pass(&mut m, &data.test_x, n, &mut pass)?;
                c.0.push(pass.clone());
            }
            Some(c.per_point(fastest))
        }
        None => None,
    };
    progress.finish();

    let columns: Vec<String> = checkpoints.iter().map(|&c| label(c)).collect();
    let times: Vec<Vec<f64>> = calls
        .iter()
        .map(|per| per.iter().map(|c| c.per_point(fastest)).collect())
        .collect();
    let table = Table {
        caption: "Figure 5.8: time of one prediction (us) vs training points processed".into(),
        columns: columns.clone(),
        rows: LEARNERS
            .iter()
            .zip(&times)
            .map(|(name, t)| Row {
                label: (*name).into(),
                ours: t.iter().map(|v| Some(*v)).collect(),
                thesis: vec![None; k],
                sd: Vec::new(),
            })
            .collect(),
    };
    let size_row = |label: String, v: Vec<f64>| Row {
        label,
        ours: v.into_iter().map(Some).collect(),
        thesis: vec![None; k],
        sd: Vec::new(),
    };
    let mut size_rows = vec![
        size_row(
            "LWPR receptive fields (all outputs)".into(),
            sizes.iter().map(|s| s.lwpr_rfs as f64).collect(),
        ),
        size_row(
            format!("SPGP pseudo-inputs (per output, M = {})", capacity),
            sizes.iter().map(|s| s.spgp_m).collect(),
        ),
        size_row(
            format!("SOGP basis vectors (per output, M = {})", capacity),
            sizes.iter().map(|s| s.sogp_m).collect(),
        ),
    ];
    for (li, name) in LEARNERS.iter().enumerate() {
        size_rows.push(size_row(
            format!("{name} held-out nMSE"),
            sizes.iter().map(|s| s.nmse[li]).collect(),
        ));
    }
    if let Some(p) = prior_nmse {
        size_rows.push(size_row("prior alone held-out nMSE".into(), vec![p; k]));
    }
    let size_table = Table {
        caption: "Figure 5.8 (deterministic companion): model size and held-out nMSE vs training points processed".into(),
        columns,
        rows: size_rows,
    };

    // Figure 5.8's qualitative claims against our clock. Differences under MARGIN count
    // as noise, not as an ordering.
    const MARGIN: f64 = 0.05;
    let lw = &times[0];
    let (spg, sog) = (&times[1], &times[2]);
    let spread = |v: &[f64]| {
        let max = v.iter().copied().fold(f64::MIN, f64::max);
        let min = v.iter().copied().fold(f64::MAX, f64::min);
        max / min
    };
    let growth = |v: &[f64]| v[k - 1] / v[0];
    let per = |f: &dyn Fn(usize) -> f64| fmt_list(&(0..k).map(f).collect::<Vec<_>>());
    let so_over_sp: Vec<f64> = (0..k).map(|c| sog[c] / spg[c]).collect();
    let claims: Vec<(&str, bool, String)> = vec![
        (
            "LWPR has the lowest prediction time at every checkpoint",
            (0..k).all(|c| lw[c] < spg[c].min(sog[c])),
            format!(
                "LWPR / fastest GP per checkpoint: {}",
                per(&|c| lw[c] / spg[c].min(sog[c]))
            ),
        ),
        (
            "LWPR's prediction time is roughly constant (largest / smallest at most 1.5)",
            spread(lw) <= 1.5,
            format!("largest / smallest: {:.2}", spread(lw)),
        ),
        (
            "SOGP is below SPGP (by more than 5 %) at every checkpoint",
            so_over_sp.iter().all(|r| *r < 1.0 - MARGIN),
            format!(
                "SOGP / SPGP per checkpoint: {}{}",
                fmt_list(&so_over_sp),
                if so_over_sp.iter().all(|r| (r - 1.0).abs() <= MARGIN) {
                    " (equal within 5 %)"
                } else {
                    ""
                }
            ),
        ),
        (
            "SPGP's prediction time grows with the data (last / first above 1.5), faster than SOGP's",
            growth(spg) > 1.5 && growth(spg) > growth(sog) * (1.0 + MARGIN),
            format!(
                "last / first: SPGP {:.2}, SOGP {:.2}, LWPR {:.2}",
                growth(spg),
                growth(sog),
                growth(lw)
            ),
        ),
    ];
    let not_reproduced: Vec<String> = claims
        .iter()
        .filter(|(_, holds, _)| !holds)
        .map(|(c, _, d)| format!("{c} ({d})"))
        .collect();
    let mut timing_notes = vec![format!(
        "us per prediction at {}: LWPR {}, SPGP {}, SOGP {}{}",
        table.columns.join(" "),
        fmt_list(lw),
        fmt_list(spg),
        fmt_list(sog),
        prior_us.map_or(String::new(), |p| format!(
            "; the prior alone {p:.2} (inside every GP prediction)"
        ))
    )];
    for (c, holds, d) in &claims {
        timing_notes.push(format!(
            "{}: {c} ({d})",
            if *holds {
                "reproduced"
            } else {
                "NOT reproduced"
            }
        ));
    }
    if opts.progress {
        // Shown on the console, since the claims' verdict is not part of the
        // deterministic notes the CLI prints.
        for t in &timing_notes {
            eprintln!("timing: {t}");
        }
    }
    let mut notes = vec![
        format!(
            "data: PUMA 560 with RTB friction tracking the asterisk (rays of {} m, strokes of {} s) under PD + feedforward with the RBD model at +{} % parameter error; every {}th tick of the 1 kHz loop is a training point ({} Hz), {} held-out points from the cycle after",
            cfg.trajectory.radius,
            cfg.trajectory.stroke_time,
            cfg.model.error * 100.0,
            every,
            cfg.measure.sample_hz,
            cfg.measure.queries
        ),
        format!(
            "learners: LWPR, SPGP and SOGP (M = {}) with the {} prior, fed the same stream; one GP background step (NCG evaluation) every {} points; timed through the controller's predict (mean only, prior included) on clones, per point the fastest of {} calls",
            capacity,
            match cfg.prior() {
                "none" => "no",
                p => p,
            },
            cfg.measure.learn_every,
            rounds
        ),
        "the thesis gives Figure 5.8 only as a plot (no numbers); its claims: LWPR lowest and roughly constant, SOGP below SPGP, SPGP growing much faster with the data as it is processed in batches".into(),
        "our SPGP is incremental FITC with a fixed set of M pseudo-inputs, so its prediction is O(M D) whatever the data, as SOGP's; whether this run reproduces the claims depends on the clock: see timing.claims and timing.not_reproduced".into(),
        "timed cells (the printed table, timing, signals) are wall-clock; the summary's table (sizes, nMSE) is deterministic".into(),
    ];
    if let (Some(first), Some(last)) = (sizes.first(), sizes.last()) {
        notes.push(format!(
            "an LWPR prediction weighs every receptive field, so its cost follows the RF count: {} at {} points, {} at {} (x{:.1}); SPGP and SOGP hold at most M = {} points per output (SOGP {:.0} at {} points), so theirs is bounded",
            first.lwpr_rfs,
            checkpoints[0],
            last.lwpr_rfs,
            checkpoints[k - 1],
            last.lwpr_rfs as f64 / first.lwpr_rfs.max(1) as f64,
            capacity,
            first.sogp_m,
            checkpoints[0]
        ));
    }
    if let Some(d) = sizes.last().map(|s| &s.detail) {
        notes.push(format!(
            "hyperparameter learning by {} points: SPGP {} optimisations completed ({} swapped in), SOGP {} ({} swapped in); until one completes a GP keeps its initial hyperparameters (and SPGP its first M novel points as pseudo-inputs)",
            d["points"], d["spgp"]["learning_runs"], d["spgp"]["swaps"], d["sogp"]["learning_runs"], d["sogp"]["swaps"]
        ));
    }
    if opts.quick {
        notes.push(format!(
            "quick mode: checkpoints and timed passes divided by {}",
            cfg.quick_divisor
        ));
    }
    let mut signals = serde_json::Map::new();
    signals.insert("prediction_time/points".into(), json!(checkpoints));
    for (name, t) in LEARNERS.iter().zip(&times) {
        signals.insert(format!("prediction_time/{name}"), json!(t));
    }
    // The log: the data run, then the prediction times at the data run's time of each
    // checkpoint.
    let log_path = match &opts.out {
        Some(dir) => {
            let series = Series {
                topic: "/prediction_time".into(),
                fields: std::iter::once("points".to_string())
                    .chain(LEARNERS.iter().map(|l| format!("{l}_us")))
                    .collect(),
                rows: checkpoints
                    .iter()
                    .enumerate()
                    .map(|(k, &c)| {
                        let mut row = vec![c as f64];
                        row.extend(times.iter().map(|t| t.get(k).copied().unwrap_or(f64::NAN)));
                        ((c * every) as f64 * DT, row)
                    })
                    .collect(),
            };
            Some(super::run_log::write_with(dir, &[&data_run], &[series])?)
        }
        None => None,
    };
    let per_learner = |f: &dyn Fn(&Calls) -> Value| -> serde_json::Map<String, Value> {
        LEARNERS
            .iter()
            .zip(&calls)
            .map(|(name, per)| {
                (
                    (*name).to_string(),
                    json!(per.iter().map(f).collect::<Vec<_>>()),
                )
            })
            .collect()
    };
    let median_json = per_learner(&|c| json!(c.per_point(median)));
    let passes_json = per_learner(&|c| json!(c.passes()));
    let summary = json!({
        "experiment": cfg.name,
        "seed": opts.seed,
        "quick": opts.quick,
        "settings": serde_json::to_value(&cfg).map_err(ExperimentError::io)?,
        "table": size_table,
        "checkpoints": sizes.iter().map(|s| s.detail.clone()).collect::<Vec<_>>(),
        "not_reproduced": size_table.disagreements(),
        "notes": notes,
        "signals": signals,
        "log": log_path.as_ref().map(|p| p.display().to_string()),
        "ticks": { "data run": data_run.ticks.0 },
        "timing": {
            "wall_s": wall.elapsed().as_secs_f64(),
            "table": table,
            "median_us": median_json,
            "passes_us": passes_json,
            "clock_ns": clock_ns(),
            "prior_us": prior_us,
            "claims": claims
                .iter()
                .map(|(c, h, d)| json!({"claim": c, "holds": h, "detail": d}))
                .collect::<Vec<_>>(),
            "not_reproduced": not_reproduced,
            "notes": timing_notes,
        },
    });
    Ok(Outcome {
        table,
        summary,
        log_path,
    })
}

fn fmt_list(v: &[f64]) -> String {
    v.iter()
        .map(|x| format!("{x:.2}"))
        .collect::<Vec<_>>()
        .join("/")
}
