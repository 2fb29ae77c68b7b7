//! Chapter 6 of the thesis (Tables 6.1-6.7): the CRS A460, joints 1-3 with the wrist
//! locked, controlled at the wrist centre through motor voltages (the DC-motor plant of
//! (2.27)-(2.29)) with quantised encoders and a 1 ms loop, tracking the figure-8 of
//! (6.1) in the horizontal plane.
//!
//! The thesis ran FF and LWPR on the real arm and SOGP in simulation; here everything
//! is simulated. The "true" arm is the shipped `crs_a460` model (its dynamic parameters
//! are assumed values, see `crates/dynamics/tests/data/README.md`); the controllers' model is the same
//! arm with a documented error (`model.error` on every inertial, friction and rotor
//! parameter), standing in for the thesis' inaccurate identified model.
//!
//! * `ff-vs-ct` (Table 6.1): FF with offline desired derivatives against CT on
//!   finite-difference, Butterworth-filtered measured velocity and acceleration.
//! * `init` (Tables 6.2, 6.3, Figures 6.4, 6.5): LWPR (100 Hz) and SOGP (10 Hz updates,
//!   hyperparameters at 1 Hz, 35 BVs) initialised by the RBD model, the gravity vector or
//!   motor babbling, learning the map (6.2) `(q, qd, qdd_d) -> v_m` over 50 cycles.
//! * `pd` (6.3.3, Figures 6.6, 6.7): PD against RBD-initialised learners, with the
//!   wrist-centre paths of the first and last cycle.
//! * `payload` (Tables 6.4, 6.5, Figures 6.8-6.12): unknown 1.1 kg and 1.6 kg payloads
//!   at the flange, then the 1.6 kg-trained models with the payload removed.
//! * `fast` (Tables 6.6, 6.7): `T_c = 5 s` after learning at `T_c = 8 s`.
//!
//! With a `[blend]` table (`scale`, per joint, V), `init` gets two more runs, not in the
//! thesis: `LWPR MB blended` and `SOGP MB blended`, the babbling-initialised learners
//! (which have no prior) with their output blended with the erroneous rigid-body model
//! by their own confidence (`invdyn_controller::blend`), so that where the babbling
//! data do not reach the model takes over instead of feedback alone. The other rows do
//! not change.
//!
//! Errors: task-space RMS error of the wrist centre along x, y, z and their mean (the
//! thesis' "Avg"), mm, over the first ("Initial") and last ("Final") cycle; per-cycle
//! per-joint RMS joint errors (deg) go to the signals `cycles/<run>` and the MCAP log.
//! The thesis' numbers printed beside ours are read from `experiments/thesis-tables.toml`
//! ([`super::thesis`], Tables 6.1-6.7).

mod sweep;

pub(crate) use sweep::sweep_bench;

use std::sync::Arc;
use std::time::Instant;

use invdyn_controller::{Blend, Gains};
use invdyn_dynamics::Model;
use invdyn_dynamics::edit::ReducedTool;
use invdyn_lwpr::LwprConfig;
use invdyn_sim::SensorConfig;
use invdyn_sim::trajectory::{
    Babbling, Figure8, Figure8Shape, IkConversion, JointTrajectory, Quantity, to_joint_space,
};
use invdyn_sogp::GpConfig;
use serde::{Deserialize, Serialize};
use serde_json::{Value, json};

use super::ch6_runs::{
    Bench, Ctl, DT, Init, Learner, Phase, RunResult, RunSpec, Samples, tool_path,
};
use super::definition::{Gains as GainsSection, Kind, ModelSection, Rates, gp_section};
use super::hyper_init::HyperInit;
use super::progress::Progress;
use super::run_log::LogSettings;
use super::runner::{PATH_EVERY, RunRecord};
use super::setup::{check_lwpr, resolve_lwpr_norm, voltage_gains};
use super::summary::Summary;
use super::{ExperimentError, Outcome, Row, RunOptions, Table, limits, thesis};

/// Motor-babbling settings of chapter 6.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BabblingConfig {
    /// The region babbled: the figure-8's joint range widened by this, rad.
    pub margin: f64,
    /// Random points visited.
    pub points: usize,
    /// Move time between points, s.
    pub move_time: f64,
    /// Dwell time of the sinusoids about each point, s.
    pub dwell_time: f64,
    /// Sinusoid amplitude, rad (every joint).
    pub amplitude: f64,
    /// Sinusoid base frequency, Hz.
    pub frequency: f64,
    /// The SOGP takes every this-many-th babbling point (thesis: 10).
    pub gp_every: usize,
}

/// The TOML definition of a chapter-6 experiment.
///
/// Validated whole before anything is simulated: the `[rates]` in
/// `(0, MAX_RATE_HZ]`, `period`, `fast_period` and the babbling run at most
/// [`limits::MAX_TRAJECTORY_S`], `gp.capacity` at most [`limits::MAX_GP_CAPACITY`], and all
/// runs of the table at most [`limits::MAX_SIMULATED_TICKS`] ticks (see
/// [`super::limits`]).
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Ch6Config {
    /// Always `ch6`.
    pub kind: Kind,
    /// Experiment name.
    pub name: String,
    /// `ff-vs-ct`, `init`, `pd`, `payload` or `fast`.
    pub table: String,
    /// Robot (the first three joints are kept, the wrist locked at zero).
    pub robot: String,
    /// `--quick` divides cycle counts and babbling points by this (at least 2 cycles).
    pub quick_divisor: f64,
    /// `error`: the relative error of every inertial, friction and rotor parameter of
    /// the controllers' model.
    pub model: ModelSection,
    /// The figure-8 of (6.1).
    pub trajectory: Ch6Trajectory,
    /// Error dynamics: `omega`, `zeta` (PD, FF, learners), `ct_omega` (CT); voltage
    /// control saturates at the motors' rated voltage (no `limit`).
    pub gains: GainsSection,
    /// `lwpr_hz` (thesis: 100), `gp_hz` (SOGP updates, thesis: 10), `hyper_hz` (SOGP
    /// hyperparameter steps, thesis: 1).
    pub rates: Rates,
    /// Cycles of every phase.
    pub durations: Ch6Durations,
    /// The payloads of the `payload` table.
    pub plant: Ch6Plant,
    /// Encoders and differentiation filters.
    pub sensors: SensorConfig,
    /// Motor babbling.
    pub babbling: BabblingConfig,
    /// LWPR parameters.
    pub lwpr: toml::Value,
    /// SOGP parameters (`GpConfig` keys; `capacity` required, thesis: 35).
    pub gp: toml::Value,
    /// Confidence blend of the `init` table's extra `MB blended` runs (`scale`: per
    /// joint, the learner uncertainty in V at which learner and model weigh equally);
    /// none: no blended runs.
    #[serde(default)]
    pub blend: Option<Blend>,
}

/// Chapter 6's `[trajectory]`: the figure-8 of (6.1) at two speeds.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Ch6Trajectory {
    /// Always `figure8`.
    pub kind: String,
    /// IK seed of the figure-8's start.
    pub ik_seed: Vec<f64>,
    /// `as-printed` (default: eq. 6.1 as printed, a parabolic arch) or `lissajous` (the
    /// eight of the thesis' Figure 6.2, in the same box).
    #[serde(default)]
    pub shape: Figure8Shape,
    /// `T_c` of the figure-8, s (thesis: 8).
    pub period: f64,
    /// `T_c` of the fast figure-8, s (thesis: 5).
    pub fast_period: f64,
    /// Multiplies the figure-8's width and length (default 1: the thesis' 0.2 m x
    /// 0.4 m); a sweep's `trajectory.amplitude` axis sets it.
    #[serde(default = "super::definition::one")]
    pub amplitude: f64,
}

/// Chapter 6's `[durations]`, in cycles.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Ch6Durations {
    /// Cycles of learning (thesis: 50).
    pub cycles: usize,
    /// Cycles on the fast figure-8.
    pub fast_cycles: usize,
    /// Cycles of the FF-vs-CT comparison (the last one is reported).
    pub ffct_cycles: usize,
}

/// Chapter 6's `[plant]`: the payloads at the flange.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Ch6Plant {
    /// Payload masses, kg (thesis: 1.1 and 1.6).
    pub payloads_kg: Vec<f64>,
    /// Rated payload, kg (thesis: 2).
    pub rated_payload: f64,
}

fn cfg_err(e: impl std::fmt::Display) -> ExperimentError {
    ExperimentError::Config(e.to_string())
}

/// The thesis' x/y/z/Avg (mm) of row `row` of its Table `table` (`6.2` to `6.7`, from
/// [`thesis`]); `None` for a row the thesis does not have (ours, e.g. `MB blended`, or a
/// payload other than its 55 % and 80 %) and for `table = ""` (a table of ours).
fn thesis_task(table: &str, row: &str) -> Result<Option<Vec<Option<f64>>>, ExperimentError> {
    if table.is_empty() {
        return Ok(None);
    }
    Ok(thesis::table(table)?.get(row).map(<[_]>::to_vec))
}

fn task_row(label: String, v: [f64; 4], thesis: Option<Vec<Option<f64>>>) -> Row {
    Row {
        label,
        ours: v.iter().map(|x| Some(*x)).collect(),
        thesis: thesis.unwrap_or_else(|| vec![None; 4]),
        sd: Vec::new(),
    }
}

fn task_table(caption: &str, rows: Vec<Row>) -> Table {
    Table {
        caption: caption.into(),
        columns: ["x", "y", "z", "Avg"].map(String::from).to_vec(),
        rows,
    }
}

/// Rows `<stem> Initial` / `<stem> Final` of phase `p` of a run, beside the thesis' rows
/// of the same keys in its Table `thesis_table` (none: `""`).
fn initial_final(
    prefix: &str,
    stem: &str,
    r: &RunResult,
    p: usize,
    thesis_table: &str,
) -> Result<[Row; 2], ExperimentError> {
    let th = |s: &str| thesis_task(thesis_table, s);
    Ok([
        task_row(
            format!("{prefix}{stem} Initial"),
            r.task_row(r.first_of(p)),
            th(&format!("{stem} Initial"))?,
        ),
        task_row(
            format!("{prefix}{stem} Final"),
            r.task_row(r.last_of(p)),
            th(&format!("{stem} Final"))?,
        ),
    ])
}

/// The mean joint error of the last three cycles of a run, deg: its converged level.
pub fn final_level(r: &RunResult) -> f64 {
    let b = r.joint_deg.len();
    let tail: Vec<f64> = (b.saturating_sub(3)..b).map(|k| r.joint_mean(k)).collect();
    tail.iter().sum::<f64>() / tail.len().max(1) as f64
}

/// How fast a learner (re-)adapts in phase `p`: the cycles until the mean joint error
/// first comes down to `target` (deg); the phase's length if it never does.
pub fn settling_cycles(r: &RunResult, p: usize, target: f64) -> usize {
    let (a, b) = (r.first_of(p), r.last_of(p));
    (a..=b)
        .find(|&k| r.joint_mean(k) <= target)
        .map_or(b - a + 1, |k| k - a)
}

fn learner_name(l: Learner) -> &'static str {
    match l {
        Learner::Lwpr => "LWPR",
        Learner::Sogp => "SOGP",
    }
}

fn init_name(i: Init) -> &'static str {
    match i {
        Init::Rbd => "RBD",
        Init::Gravity => "Grav",
        Init::Babbling => "MB",
    }
}

fn learned(l: Learner, i: Init, phases: Vec<Phase>, paths: bool) -> RunSpec {
    RunSpec {
        label: format!("{} {}", learner_name(l), init_name(i)),
        ctl: Ctl::Learned(l, i),
        phases,
        paths,
        blend: false,
    }
}

fn slow(cycles: usize, payload: f64) -> Phase {
    Phase {
        fast: false,
        cycles,
        payload,
    }
}

impl Ch6Config {
    /// Cycles of a phase in force: `c`, or in quick mode `c / quick_divisor` (at least 2).
    fn shorten(&self, c: usize, quick: bool) -> usize {
        if quick {
            ((c as f64 / self.quick_divisor).round() as usize).max(2)
        } else {
            c
        }
    }

    /// Checks the whole definition before anything is simulated: types, ranges and
    /// finiteness of every key, what the table needs, the learner configurations (each
    /// learner is built once), and the ticks of all runs against
    /// [`limits::MAX_SIMULATED_TICKS`]. Returns the ticks the runs will simulate.
    fn validate(&self, quick: bool) -> Result<u64, ExperimentError> {
        use limits::{all_finite, bad, non_negative, positive};
        if self.kind != Kind::Ch6 {
            return Err(bad(format!("kind `{}` is not `ch6`", self.kind.as_str())));
        }
        let table = self.table.as_str();
        if !matches!(table, "ff-vs-ct" | "init" | "pd" | "payload" | "fast") {
            return Err(bad(format!(
                "table `{table}` is not one of ff-vs-ct, init, pd, payload, fast"
            )));
        }
        limits::quick_divisor(self.quick_divisor)?;
        self.model.validate()?;
        if self.trajectory.kind != "figure8" {
            return Err(bad(format!(
                "`trajectory.kind` is `{}`; chapter 6 runs on `figure8`",
                self.trajectory.kind
            )));
        }
        all_finite("trajectory.ik_seed", &self.trajectory.ik_seed)?;
        positive("trajectory.amplitude", self.trajectory.amplitude)?;
        let ls = limits::trajectory("trajectory.period", self.trajectory.period)?;
        let lf = limits::trajectory("trajectory.fast_period", self.trajectory.fast_period)?;
        for (key, c) in [
            ("durations.cycles", self.durations.cycles),
            ("durations.fast_cycles", self.durations.fast_cycles),
            ("durations.ffct_cycles", self.durations.ffct_cycles),
        ] {
            if c == 0 {
                return Err(bad(format!("`{key}` must be at least 1")));
            }
        }
        self.gains.validate(false)?;
        if self.gains.limit.is_some() {
            return Err(bad(
                "`gains.limit`: chapter 6's voltages saturate at the motors' rated voltage",
            ));
        }
        for key in ["lwpr_hz", "gp_hz", "hyper_hz"] {
            self.rates.get(key)?;
        }
        let capacity = self
            .gp_config()?
            .capacity
            .ok_or_else(|| bad("`gp.capacity` is needed (thesis: 35)"))?;
        limits::gp_capacity("gp.capacity", capacity)?;
        for (i, p) in self.plant.payloads_kg.iter().enumerate() {
            non_negative(&format!("plant.payloads_kg[{i}]"), *p)?;
        }
        if table == "payload" && self.plant.payloads_kg.len() != 2 {
            return Err(bad(format!(
                "`plant.payloads_kg` needs two masses for table `payload` (thesis: 1.1 and 1.6 kg), got {}",
                self.plant.payloads_kg.len()
            )));
        }
        positive("plant.rated_payload", self.plant.rated_payload)?;
        if self.babbling.gp_every == 0 {
            return Err(bad("`babbling.gp_every` must be at least 1"));
        }
        let b = &self.babbling;
        non_negative("babbling.margin", b.margin)?;
        if b.points == 0 {
            return Err(bad("`babbling.points` must be at least 1"));
        }
        positive("babbling.move_time", b.move_time)?;
        positive("babbling.dwell_time", b.dwell_time)?;
        non_negative("babbling.amplitude", b.amplitude)?;
        positive("babbling.frequency", b.frequency)?;
        let babbling_len = limits::trajectory(
            "babbling.points",
            babbling_points(self, quick) as f64 * (b.move_time + b.dwell_time),
        )? + 1;
        let lwpr = LwprConfig::from_toml_str(&toml::to_string(&self.lwpr).map_err(cfg_err)?)
            .map_err(|e| bad(format!("lwpr: {e}")))?;
        check_lwpr("lwpr", &lwpr, 9, 3)?;
        if let Some(bl) = &self.blend {
            if bl.scale.len() != 3 {
                return Err(bad(format!(
                    "`blend.scale` has {} values, chapter 6 controls 3 joints",
                    bl.scale.len()
                )));
            }
            for (i, v) in bl.scale.iter().enumerate() {
                positive(&format!("blend.scale[{i}]"), *v)?;
            }
        }
        limits::gp_learner("sogp", &self.gp_config()?, 9, 3)?;
        // The ticks of every run of the table.
        let cycles = self.shorten(self.durations.cycles, quick) as u64;
        let fast = self.shorten(self.durations.fast_cycles, quick) as u64;
        let mut budget = limits::Budget::default();
        match table {
            "ff-vs-ct" => budget.add("ffct_cycles", 2 * self.durations.ffct_cycles as u64, ls)?,
            "init" => {
                budget.add("babbling", 1, babbling_len)?;
                budget.add("cycles", 6 * cycles, ls)?;
                budget.add("FF", 2, ls)?;
                if self.blend.is_some() {
                    budget.add("blended cycles", 2 * cycles, ls)?;
                }
            }
            "pd" => {
                budget.add("PD", 2, ls)?;
                budget.add("cycles", 2 * cycles, ls)?;
            }
            "payload" => {
                budget.add("cycles", 8 * cycles, ls)?;
                budget.add("FF", 6, ls)?;
            }
            _ => {
                budget.add("cycles", 4 * cycles, ls)?;
                budget.add("fast_cycles", 4 * fast, lf)?;
                budget.add("FF", 2, lf)?;
            }
        }
        Ok(budget.total())
    }

    /// The SOGP settings: the `[gp]` table (`GpConfig` keys).
    fn gp_config(&self) -> Result<GpConfig, ExperimentError> {
        let (gp, hyper_init) = gp_section(Some(&self.gp))?;
        if hyper_init != HyperInit::default() {
            return Err(limits::bad(
                "`gp.hyper_init`: chapter 6 initialises by `init` (RBD, gravity, babbling)",
            ));
        }
        Ok(gp)
    }
}

/// Parses and validates a chapter-6 definition.
/// Parses and validates a chapter-6 definition; returns it and the ticks its runs
/// simulate.
fn prepare(text: &str, opts: &RunOptions) -> Result<(Ch6Config, u64), ExperimentError> {
    let cfg: Ch6Config = toml::from_str(text).map_err(cfg_err)?;
    let ticks = cfg.validate(opts.quick)?;
    Ok((cfg, ticks))
}

/// Checks a chapter-6 definition whole, as [`run`] does before simulating anything
/// (the robot and the IK of the trajectories are checked by [`run`] before its first
/// run, too).
pub fn check(text: &str, opts: &RunOptions) -> Result<(), ExperimentError> {
    prepare(text, opts).map(drop)
}

/// Runs a chapter-6 experiment from its TOML text.
/// The figure-8 of (6.1) with period `t_c` rounded to whole control periods (so that
/// every cycle ends where the next begins: a period between two ticks would make the
/// tabulated trajectory jump at every wrap), in `t`'s shape and size.
fn figure8(t: &Ch6Trajectory, t_c: f64) -> Figure8 {
    let t_c = (t_c / DT).round().max(1.0) * DT;
    let mut f = Figure8::thesis_ch6(t_c).with_shape(t.shape);
    f.width *= t.amplitude;
    f.length *= t.amplitude;
    f
}

/// The bench of a checked definition: the plant (the first three joints, wrist
/// locked), the controllers' erroneous model, both figure-8s and their paths, gains,
/// learners and rates (no babbling data yet); `out`: runs keep a log.
pub(crate) fn bench(
    cfg: &Ch6Config,
    progress: Progress,
    out: bool,
) -> Result<Bench, ExperimentError> {
    let full = Model::load(&cfg.robot).map_err(ExperimentError::dynamics)?;
    if full.dof() < 3 {
        return Err(cfg_err("chapter 6 needs a robot with at least 3 joints"));
    }
    let locked = vec![0.0; full.dof() - 3];
    let plant = full
        .reduced(3, &locked, ReducedTool::LinkFrame(3))
        .map_err(ExperimentError::dynamics)?;
    let flange_tool = full
        .reduced(3, &locked, ReducedTool::Original)
        .map_err(ExperimentError::dynamics)?;
    // The flange in the wrist-centre frame: where the payloads sit.
    let flange = (plant.tool().inverse() * flange_tool.tool())
        .translation
        .vector;
    let model = plant
        .with_parameter_error(cfg.model.error, invdyn_dynamics::ParameterError::ALL)
        .map_err(ExperimentError::dynamics)?;
    let conv = IkConversion::default();
    let slow_traj = to_joint_space(
        &plant,
        &figure8(&cfg.trajectory, cfg.trajectory.period),
        &cfg.trajectory.ik_seed,
        &conv,
    )
    .map_err(ExperimentError::sim)?;
    let fast_traj = to_joint_space(
        &plant,
        &figure8(&cfg.trajectory, cfg.trajectory.fast_period),
        &cfg.trajectory.ik_seed,
        &conv,
    )
    .map_err(ExperimentError::sim)?;
    let (lo, hi) = joint_range(&slow_traj);
    let centre: Vec<f64> = lo.iter().zip(&hi).map(|(l, h)| 0.5 * (l + h)).collect();
    let mut lwpr = LwprConfig::from_toml_str(&toml::to_string(&cfg.lwpr).map_err(cfg_err)?)
        .map_err(cfg_err)?;
    resolve_lwpr_norm(&mut lwpr, &slow_traj)?;
    let gp = cfg.gp_config()?;
    // Every payload on the plant, checked before any run (the runs attach them).
    for (i, &p) in cfg.plant.payloads_kg.iter().enumerate() {
        if p > 0.0 {
            plant
                .with_point_payload(p, flange)
                .map_err(|e| cfg_err(format!("payloads[{i}] = {p} kg: {e}")))?;
        }
    }
    // The sensors are built by every run; check their settings once before any run.
    invdyn_sim::Sensors::new(&plant, DT, cfg.sensors.clone())
        .map_err(|e| cfg_err(format!("sensors: {e}")))?;
    Ok(Bench {
        slow_path: tool_path(&plant, &slow_traj)?,
        fast_path: tool_path(&plant, &fast_traj)?,
        gains_v: voltage_gains(&model, &centre, cfg.gains.omega, cfg.gains.zeta)?,
        gains_ct: Gains::from_natural_frequency(3, cfg.gains.ct_omega(), cfg.gains.zeta),
        sensors: cfg.sensors.clone(),
        flange,
        lwpr,
        gp,
        lwpr_hz: cfg.rates.get("lwpr_hz")?,
        sogp_hz: cfg.rates.get("gp_hz")?,
        hyper_hz: cfg.rates.get("hyper_hz")?,
        babbling: None,
        sogp_babbling_every: cfg.babbling.gp_every,
        blend: cfg.blend.clone(),
        progress,
        log: out.then(LogSettings::default),
        plant,
        model,
        slow: slow_traj,
        fast: fast_traj,
    })
}

pub fn run(text: &str, opts: &RunOptions) -> Result<Outcome, ExperimentError> {
    let wall = Instant::now();
    let (cfg, total_ticks) = prepare(text, opts)?;
    let progress = Progress::from_options(opts, total_ticks, "ticks");
    progress.message(&cfg.name);
    let cycles = cfg.shorten(cfg.durations.cycles, opts.quick);
    let fast_cycles = cfg.shorten(cfg.durations.fast_cycles, opts.quick);
    let mut bench = bench(&cfg, progress.clone(), opts.out.is_some())?;
    let mut notes = vec![
        format!(
            "plant: CRS A460 joints 1-3 (wrist locked at 0, tool at the wrist centre), motor-voltage input, RK4 at 1 kHz; controllers' model: the plant with +{} % on every inertial, friction and rotor-inertia parameter (the thesis' identified model was inaccurate by an unknown amount)",
            cfg.model.error * 100.0
        ),
        format!(
            "sensors: encoders quantised at 4 x lines x gear counts per revolution, velocity and acceleration by differences through 2nd-order Butterworth filters at {} Hz; gains: PD/FF/learners error dynamics at {} rad/s (voltage gains = torque gains / (g_r k_m / r_a)), CT at {} rad/s (our choices; the thesis gives none)",
            cfg.sensors
                .cutoff_hz
                .map_or("no".to_string(), |c| c.to_string()),
            cfg.gains.omega,
            cfg.gains.ct_omega()
        ),
        format!(
            "learners learn (6.2) (q, qd, qdd_d) -> v_m from the measured state and the applied voltage: LWPR at {} Hz, SOGP at {} Hz with hyperparameter steps at {} Hz and {} BVs; LWPR is simulated here too (the thesis ran it on the real arm)",
            bench.lwpr_hz,
            bench.sogp_hz,
            bench.hyper_hz,
            bench.gp.capacity.unwrap_or_default()
        ),
    ];
    if opts.quick {
        notes.push(format!(
            "quick mode: {cycles} cycles instead of {} (fast: {fast_cycles}), babbling points divided by {}",
            cfg.durations.cycles, cfg.quick_divisor
        ));
    }
    let seed = opts.seed;
    let mut signals = serde_json::Map::new();
    let mut extra = serde_json::Map::new();
    let (table, runs): (Table, Vec<RunResult>) = match cfg.table.as_str() {
        "ff-vs-ct" => {
            let c = cfg.durations.ffct_cycles;
            let specs = [("FF", Ctl::Ff), ("CT", Ctl::Ct)].map(|(l, ctl)| RunSpec {
                label: l.into(),
                ctl,
                phases: vec![slow(c, 0.0)],
                paths: false,
                blend: false,
            });
            let runs = bench.run_all(&specs, seed)?;
            let thesis = thesis::table("6.1")?;
            let rows = runs
                .iter()
                .map(|r| {
                    let j = &r.joint_deg[r.joint_deg.len() - 1];
                    let mut ours: Vec<Option<f64>> = j.iter().map(|x| Some(*x)).collect();
                    ours.push(Some(j.iter().sum::<f64>() / 3.0));
                    Ok(Row {
                        label: r.label.clone(),
                        ours,
                        thesis: thesis.row(&r.label)?,
                        sd: Vec::new(),
                    })
                })
                .collect::<Result<_, ExperimentError>>()?;
            notes.push(format!("RMS joint error over cycle {c} of {c}"));
            (
                Table {
                    caption: "Table 6.1: FF vs CT RMS joint-space error (deg)".into(),
                    columns: ["joint 1", "joint 2", "joint 3", "Avg"]
                        .map(String::from)
                        .to_vec(),
                    rows,
                },
                runs,
            )
        }
        "init" => {
            let data = babble(&bench, &cfg, opts.quick, seed)?;
            notes.push(format!(
                "motor babbling: {} points of the plant under FF control with the erroneous model ({} random points about the figure-8's joint range +- {} rad); LWPR trains on all, SOGP on every {}th ({} points)",
                data.0.len(),
                babbling_points(&cfg, opts.quick),
                cfg.babbling.margin,
                cfg.babbling.gp_every,
                data.0.len().div_ceil(cfg.babbling.gp_every.max(1))
            ));
            extra.insert("babbling_points".into(), json!(data.0.len()));
            bench.babbling = Some(Arc::new(data));
            let mut specs = Vec::new();
            for l in [Learner::Lwpr, Learner::Sogp] {
                for i in [Init::Rbd, Init::Gravity, Init::Babbling] {
                    specs.push(learned(l, i, vec![slow(cycles, 0.0)], false));
                }
            }
            specs.push(RunSpec {
                label: "FF".into(),
                ctl: Ctl::Ff,
                phases: vec![slow(2, 0.0)],
                paths: false,
                blend: false,
            });
            // Not in the thesis: the babbling-initialised learners (no prior) blended
            // with the erroneous model by their confidence, after the thesis' rows.
            if cfg.blend.is_some() {
                for l in [Learner::Lwpr, Learner::Sogp] {
                    let mut b = learned(l, Init::Babbling, vec![slow(cycles, 0.0)], false);
                    b.label = format!("{} blended", b.label);
                    b.blend = true;
                    specs.push(b);
                }
            }
            let runs = bench.run_all(&specs, seed)?;
            let mut rows = Vec::new();
            let mut weights = Vec::new();
            for (r, spec) in runs.iter().zip(&specs) {
                match spec.ctl {
                    Ctl::Learned(l, i) => {
                        let t = if l == Learner::Lwpr { "6.2" } else { "6.3" };
                        let stem = if spec.blend {
                            weights.push(format!(
                                "{} {:.2}",
                                r.label,
                                r.blend_weight.unwrap_or(f64::NAN)
                            ));
                            format!("{} blended", init_name(i))
                        } else {
                            init_name(i).to_string()
                        };
                        rows.extend(initial_final(
                            &format!("{} ", learner_name(l)),
                            &stem,
                            r,
                            0,
                            t,
                        )?);
                    }
                    _ => rows.push(task_row("FF".into(), r.task_row(r.last_of(0)), None)),
                }
            }
            if let Some(bl) = &cfg.blend {
                notes.push(format!(
                    "rows `MB blended`: the motor-babbling-initialised learners with their output blended with the erroneous rigid-body model by their own confidence, w = s^2 / (s^2 + std^2) per joint with s = {:?} V (LWPR: confidence bound / sqrt(max activation); SOGP: latent predictive standard deviation); not in the thesis. Mean learner weight over the run: {}",
                    bl.scale,
                    weights.join(", ")
                ));
            }
            (
                task_table(
                    "Tables 6.2 (LWPR) and 6.3 (SOGP): initialisation - task-space RMS error (mm)",
                    rows,
                ),
                runs,
            )
        }
        "pd" => {
            let specs = vec![
                RunSpec {
                    label: "PD".into(),
                    ctl: Ctl::Pd,
                    phases: vec![slow(2, 0.0)],
                    paths: true,
                    blend: false,
                },
                learned(Learner::Lwpr, Init::Rbd, vec![slow(cycles, 0.0)], true),
                learned(Learner::Sogp, Init::Rbd, vec![slow(cycles, 0.0)], true),
            ];
            let runs = bench.run_all(&specs, seed)?;
            let mut rows = vec![task_row(
                "PD".into(),
                runs[0].task_row(runs[0].last_of(0)),
                None,
            )];
            for (r, l) in runs[1..].iter().zip([Learner::Lwpr, Learner::Sogp]) {
                rows.extend(initial_final(
                    &format!("{} ", learner_name(l)),
                    "RBD",
                    r,
                    0,
                    "",
                )?);
            }
            (
                task_table(
                    "Section 6.3.3 (Figures 6.6, 6.7): PD vs RBD-initialised learners - task-space RMS error (mm)",
                    rows,
                ),
                runs,
            )
        }
        "payload" => {
            if cfg.plant.payloads_kg.len() != 2 {
                return Err(cfg_err(
                    "payloads needs two masses (thesis: 1.1 and 1.6 kg)",
                ));
            }
            let (p1, p2) = (cfg.plant.payloads_kg[0], cfg.plant.payloads_kg[1]);
            let mut specs = Vec::new();
            for l in [Learner::Lwpr, Learner::Sogp] {
                let mut a = learned(l, Init::Rbd, vec![slow(cycles, 0.0)], false);
                a.label = format!("{} no load", learner_name(l));
                let mut b = learned(l, Init::Rbd, vec![slow(cycles, p1)], false);
                b.label = format!("{} {p1} kg", learner_name(l));
                let mut c = learned(
                    l,
                    Init::Rbd,
                    vec![slow(cycles, p2), slow(cycles, 0.0)],
                    false,
                );
                c.label = format!("{} {p2} kg then removed", learner_name(l));
                specs.extend([a, b, c]);
            }
            for p in [0.0, p1, p2] {
                specs.push(RunSpec {
                    label: format!("FF {p} kg"),
                    ctl: Ctl::Ff,
                    phases: vec![slow(2, p)],
                    paths: false,
                    blend: false,
                });
            }
            let runs = bench.run_all(&specs, seed)?;
            let pct = |p: f64| format!("{:.0}%", 100.0 * p / cfg.plant.rated_payload);
            let mut rows = Vec::new();
            let mut settle = serde_json::Map::new();
            for (li, l) in [Learner::Lwpr, Learner::Sogp].into_iter().enumerate() {
                let t = if l == Learner::Lwpr { "6.4" } else { "6.5" };
                let pre = format!("{} ", learner_name(l));
                let base = 3 * li;
                rows.extend(initial_final(&pre, "No Load", &runs[base], 0, t)?);
                rows.extend(initial_final(&pre, &pct(p1), &runs[base + 1], 0, t)?);
                rows.extend(initial_final(&pre, &pct(p2), &runs[base + 2], 0, t)?);
                let removed = &runs[base + 2];
                rows.extend(initial_final(
                    &pre,
                    &format!("{} trained, removed", pct(p2)),
                    removed,
                    1,
                    t,
                )?);
                // Re-adaptation: cycles until the error is back within 1.5x of the level the
                // same learner reaches without any payload.
                let target = 1.5 * final_level(&runs[base]);
                let (with, after) = (
                    settling_cycles(removed, 0, target),
                    settling_cycles(removed, 1, target),
                );
                settle.insert(
                    learner_name(l).into(),
                    json!({ "with_payload": with, "after_removal": after, "target_deg": target }),
                );
                notes.push(format!(
                    "{}: cycles until the mean joint error is within 1.5x of its no-load final level ({target:.3} deg): {with} of {cycles} with the {p2} kg payload, {after} of {cycles} after its removal ({cycles} = never)",
                    learner_name(l),
                ));
            }
            for r in &runs[6..] {
                rows.push(task_row(r.label.clone(), r.task_row(r.last_of(0)), None));
            }
            extra.insert("settling_cycles".into(), Value::Object(settle));
            notes.push(format!(
                "payloads: point masses at the flange ({:.4} m beyond the wrist centre), unknown to every model",
                bench.flange.norm()
            ));
            (
                task_table(
                    "Tables 6.4 (LWPR) and 6.5 (SOGP): end-effector loading - task-space RMS error (mm)",
                    rows,
                ),
                runs,
            )
        }
        "fast" => {
            let mut specs = Vec::new();
            for l in [Learner::Lwpr, Learner::Sogp] {
                for i in [Init::Rbd, Init::Gravity] {
                    specs.push(learned(
                        l,
                        i,
                        vec![
                            slow(cycles, 0.0),
                            Phase {
                                fast: true,
                                cycles: fast_cycles,
                                payload: 0.0,
                            },
                        ],
                        false,
                    ));
                }
            }
            specs.push(RunSpec {
                label: "FF fast".into(),
                ctl: Ctl::Ff,
                phases: vec![Phase {
                    fast: true,
                    cycles: 2,
                    payload: 0.0,
                }],
                paths: false,
                blend: false,
            });
            let runs = bench.run_all(&specs, seed)?;
            let mut rows = Vec::new();
            for (r, spec) in runs.iter().zip(&specs) {
                match spec.ctl {
                    Ctl::Learned(l, i) => {
                        let t = if l == Learner::Lwpr { "6.6" } else { "6.7" };
                        rows.extend(initial_final(
                            &format!("{} ", learner_name(l)),
                            init_name(i),
                            r,
                            1,
                            t,
                        )?);
                    }
                    _ => rows.push(task_row("FF".into(), r.task_row(r.last_of(0)), None)),
                }
            }
            notes.push(format!(
                "each learner first learns {cycles} cycles at T_c = {} s, then follows T_c = {} s for {fast_cycles} cycles (Initial/Final: first/last fast cycle)",
                cfg.trajectory.period, cfg.trajectory.fast_period
            ));
            (
                task_table(
                    "Tables 6.6 (LWPR) and 6.7 (SOGP): fast trajectory - task-space RMS error (mm)",
                    rows,
                ),
                runs,
            )
        }
        other => {
            return Err(cfg_err(format!(
                "table `{other}` is not one of ff-vs-ct, init, pd, payload, fast"
            )));
        }
    };
    for r in &runs {
        signals.insert(format!("cycles/{}", r.label), json!(r.joint_deg));
        signals.insert(format!("task_cycles/{}", r.label), json!(r.task_mm));
        if let Some((first, last)) = &r.paths {
            signals.insert(format!("path/{} initial", r.label), json!(first));
            signals.insert(format!("path/{} final", r.label), json!(last));
        }
    }
    if runs.iter().any(|r| r.paths.is_some()) {
        // The paths are of the slow figure-8, every PATH_EVERY-th sample of a cycle; `time`
        // is their sample time from the cycle's start, s (as chapter 4's traces).
        let desired: Vec<[f64; 3]> = bench
            .slow_path
            .iter()
            .step_by(PATH_EVERY)
            .map(|p| [p.x, p.y, p.z])
            .collect();
        let time: Vec<f64> = (0..desired.len())
            .map(|i| (i * PATH_EVERY) as f64 * bench.slow.dt())
            .collect();
        signals.insert("time".into(), json!(time));
        signals.insert("path/desired".into(), json!(desired));
    }
    let updates: serde_json::Map<String, Value> = runs
        .iter()
        .map(|r| (r.label.clone(), json!(r.updates)))
        .collect();
    let records: Vec<&RunRecord> = runs.iter().map(|r| &r.record).collect();
    let log_path = super::run_log::write_to(opts.out.as_deref(), &records)?;
    let mut summary = Summary {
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
    summary["updates"] = json!(updates);
    for (k, v) in extra {
        summary[k] = v;
    }
    progress.finish();
    Ok(Outcome {
        table,
        summary,
        log_path,
    })
}

fn babbling_points(cfg: &Ch6Config, quick: bool) -> usize {
    if quick {
        ((cfg.babbling.points as f64 / cfg.quick_divisor).round() as usize).max(3)
    } else {
        cfg.babbling.points
    }
}

/// The smallest and largest angle of every joint over a trajectory.
fn joint_range(traj: &JointTrajectory) -> (Vec<f64>, Vec<f64>) {
    (0..traj.dof())
        .map(|i| {
            let c = traj.column(Quantity::Position, i);
            (
                c.iter().cloned().fold(f64::MAX, f64::min),
                c.iter().cloned().fold(f64::MIN, f64::max),
            )
        })
        .unzip()
}

/// Motor babbling about the figure-8's joint range, run on the plant.
fn babble(
    bench: &Bench,
    cfg: &Ch6Config,
    quick: bool,
    seed: u64,
) -> Result<Samples, ExperimentError> {
    let b = &cfg.babbling;
    let (lo, hi) = joint_range(&bench.slow);
    let lower: Vec<f64> = lo.iter().map(|v| v - b.margin).collect();
    let upper: Vec<f64> = hi.iter().map(|v| v + b.margin).collect();
    let babbling = Babbling {
        lower,
        upper,
        start: bench.slow.sample(0).0.to_vec(),
        points: babbling_points(cfg, quick),
        move_time: b.move_time,
        dwell_time: b.dwell_time,
        amplitude: vec![b.amplitude; 3],
        frequency: b.frequency,
        seed: seed.wrapping_add(1000),
    };
    let traj = babbling.tabulate(DT).map_err(ExperimentError::sim)?;
    bench.babble(&traj, seed.wrapping_add(2000))
}
