//! The moving parts of the chapter-6 experiments: the CRS A460 wrist-centre plant under
//! motor-voltage control with quantised encoders, one controller per run (PD, FF, CT or a
//! learner with its initialisation), and a run as a sequence of phases (so many cycles of
//! a figure-8, with or without a payload) measured cycle by cycle.
//!
//! This is chapter 6's vocabulary: [`Bench`] becomes a [`Rig`] and every [`RunSpec`] a
//! plan of [`super::plan`], carried out by the one runner of [`super::runner`]. Every
//! run is self-contained and seeded, so runs go on a bounded pool of threads and the
//! results do not depend on scheduling or on the pool's size.

use std::sync::Arc;

use invdyn_controller::{AdaptiveConfig, Blend, Gains, Output, TickReport, TrainingAcceleration};
use invdyn_dynamics::{Model, Workspace, forward_kinematics};
use invdyn_lwpr::LwprConfig;
use invdyn_sim::trajectory::JointTrajectory;
use invdyn_sim::{Actuation, PlantConfig, SensorConfig};
use invdyn_sogp::GpConfig;
use nalgebra::Vector3;

use super::ExperimentError;
use super::plan::{self, ControllerSpec, Law, Learned, Prior, Record};
use super::progress::Progress;
use super::rig::Rig;
use super::run_log::LogSettings;
use super::runner::{self, RunRecord};

/// The control period of the CRS loop: [`super::limits::DT`], 1 ms (the Wincon minimum).
pub use super::limits::DT;

/// Which learner.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Learner {
    /// LWPR, updates at `lwpr_hz`.
    Lwpr,
    /// SOGP, updates at `sogp_hz`, hyperparameters at `hyper_hz`.
    Sogp,
}

/// How a learner starts (thesis 6.3.2).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Init {
    /// Prior: the erroneous rigid-body + motor model (5.2.1, 5.3).
    Rbd,
    /// Prior: only the gravity voltages of the erroneous model.
    Gravity,
    /// No prior; trained offline on motor-babbling data of the plant.
    Babbling,
}

/// The controller of a run.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Ctl {
    /// Independent-joint PD (no gravity compensation).
    Pd,
    /// Feedforward with the erroneous model (desired derivatives computed offline).
    Ff,
    /// Computed torque with the erroneous model on filtered measured derivatives.
    Ct,
    /// Learned feedforward.
    Learned(Learner, Init),
}

/// One stretch of a run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Phase {
    /// Follow the fast figure-8 (`T_c` fast) instead of the slow one.
    pub fast: bool,
    /// Cycles of the trajectory.
    pub cycles: usize,
    /// Payload mass at the flange, kg (`0`: none).
    pub payload: f64,
}

/// A run to make.
#[derive(Debug, Clone)]
pub struct RunSpec {
    /// Name (row label stem and signal label).
    pub label: String,
    /// Controller.
    pub ctl: Ctl,
    /// Phases, in order.
    pub phases: Vec<Phase>,
    /// Record the wrist-centre path of the first and last cycle.
    pub paths: bool,
    /// A learned controller blends its learner's output with the prior (its fallback
    /// model) by the learner's confidence, with [`Bench::blend`] (not in the thesis).
    pub blend: bool,
}

/// Training samples `(x, y)`: rows `[q, qd, qdd_d]` and the applied voltages.
pub use super::rig::Samples;

/// A wrist-centre path, m.
pub use super::runner::Path3;

/// What a run measured.
#[derive(Debug, Clone)]
pub struct RunResult {
    /// The spec's label.
    pub label: String,
    /// Per cycle, per joint RMS joint error, deg.
    pub joint_deg: Vec<Vec<f64>>,
    /// Per cycle, RMS task-space error along x, y, z, mm.
    pub task_mm: Vec<[f64; 3]>,
    /// Index of the first cycle of each phase.
    pub phase_start: Vec<usize>,
    /// Wrist-centre path of the first and the last cycle (every 10th sample), m.
    pub paths: Option<(Path3, Path3)>,
    /// Training samples the learner processed.
    pub updates: u64,
    /// Simulated time at the end of every cycle, s.
    pub cycle_end_s: Vec<f64>,
    /// Mean learner weight of a blended run (`None`: not blended).
    pub blend_weight: Option<f64>,
    /// Tick statistics on the deterministic learning clock, and in wall time.
    pub ticks: Option<(TickReport, TickReport)>,
    /// Everything the runner recorded (for the log).
    pub record: RunRecord,
}

impl RunResult {
    /// Task error of cycle `k` with the thesis' average (mean of x, y, z), mm.
    pub fn task_row(&self, k: usize) -> [f64; 4] {
        let t = self.task_mm[k];
        [t[0], t[1], t[2], (t[0] + t[1] + t[2]) / 3.0]
    }
    /// The first cycle of phase `p`.
    pub fn first_of(&self, p: usize) -> usize {
        self.phase_start[p]
    }
    /// The last cycle of phase `p`.
    pub fn last_of(&self, p: usize) -> usize {
        self.phase_start
            .get(p + 1)
            .map_or(self.task_mm.len(), |s| *s)
            - 1
    }
    /// Mean over joints of the per-cycle joint errors, deg.
    pub fn joint_mean(&self, k: usize) -> f64 {
        let c = &self.joint_deg[k];
        c.iter().sum::<f64>() / c.len() as f64
    }
}

/// Settings every run shares.
#[derive(Clone)]
pub struct Bench {
    /// The true plant: CRS A460 joints 1-3, wrist locked, tool at the wrist centre.
    pub plant: Model,
    /// The controllers' model: the plant with the parameter error.
    pub model: Model,
    /// Slow and fast joint trajectories (one cycle each, periodic).
    pub slow: JointTrajectory,
    /// Fast trajectory.
    pub fast: JointTrajectory,
    /// Desired wrist-centre positions of every sample of the slow and fast cycles.
    pub slow_path: Vec<Vector3<f64>>,
    /// Fast path.
    pub fast_path: Vec<Vector3<f64>>,
    /// Voltage gains of PD, FF and the learners.
    pub gains_v: Gains,
    /// Acceleration gains of CT.
    pub gains_ct: Gains,
    /// Sensor settings (quantised encoders, filtered differences).
    pub sensors: SensorConfig,
    /// Flange position in the tool (wrist-centre) frame: where payloads sit, m.
    pub flange: Vector3<f64>,
    /// LWPR settings.
    pub lwpr: LwprConfig,
    /// SOGP settings.
    pub gp: GpConfig,
    /// LWPR update rate, Hz.
    pub lwpr_hz: f64,
    /// SOGP update rate, Hz.
    pub sogp_hz: f64,
    /// SOGP hyperparameter rate, Hz.
    pub hyper_hz: f64,
    /// Motor-babbling training data `(x, v)`, rows `[q, qd, qdd_d]` (for `Init::Babbling`).
    pub babbling: Option<Arc<Samples>>,
    /// SOGP takes every this-many-th babbling point.
    pub sogp_babbling_every: usize,
    /// The confidence blend of runs with [`RunSpec::blend`].
    pub blend: Option<Blend>,
    /// The progress display, advanced by every cycle run.
    pub(crate) progress: Progress,
    /// What runs keep for the MCAP log (`None`: no log).
    pub log: Option<LogSettings>,
}

/// Desired tool positions of every sample of `traj`.
pub fn tool_path(
    model: &Model,
    traj: &JointTrajectory,
) -> Result<Vec<Vector3<f64>>, ExperimentError> {
    let mut ws = Workspace::new(model);
    (0..traj.len())
        .map(|k| {
            forward_kinematics(model, &mut ws, traj.sample(k).0)
                .map(|t| t.translation.vector)
                .map_err(ExperimentError::dynamics)
        })
        .collect()
}

impl Bench {
    /// The rig of the bench: the CRS plant under voltage control, its slow and fast
    /// figure-8s (trajectories 0 and 1, with their wrist-centre paths), payloads at the
    /// flange, the learning clock.
    pub fn rig(&self) -> Rig {
        Rig {
            plants: vec![self.plant.clone()],
            plant_config: PlantConfig {
                dt: DT,
                actuation: Actuation::Voltage,
                ..PlantConfig::default()
            },
            sensors: self.sensors.clone(),
            model: self.model.clone(),
            output: Output::Voltage,
            gains: self.gains_v.clone(),
            gains_ct: self.gains_ct.clone(),
            limits: self
                .plant
                .joints()
                .iter()
                .map(|j| j.motor.map_or(f64::INFINITY, |m| m.v_max))
                .collect(),
            costs: super::setup::LEARNING_COSTS,
            // (6.2): the learned map is (q, qd, qdd_d) -> v_m.
            acceleration: TrainingAcceleration::Desired,
            adaptive: AdaptiveConfig::default(),
            trajectories: vec![self.slow.clone(), self.fast.clone()],
            tool_paths: vec![Some(self.slow_path.clone()), Some(self.fast_path.clone())],
            payload_site: self.flange,
            babbling: self.babbling.clone(),
            gp_babbling_every: self.sogp_babbling_every,
            hyper_batch: None,
            scale: 1.0,
            progress: self.progress.clone(),
            log: self.log,
        }
    }

    /// The plan of a run.
    pub(crate) fn plan(&self, spec: &RunSpec) -> Result<plan::RunSpec, ExperimentError> {
        let controller = match spec.ctl {
            Ctl::Pd => ControllerSpec::new(Law::Pd),
            Ctl::Ff => ControllerSpec::new(Law::Feedforward),
            Ctl::Ct => ControllerSpec::new(Law::ComputedTorque),
            Ctl::Learned(l, init) => {
                let (learner, update_hz, background_hz) = match l {
                    Learner::Lwpr => (plan::Learner::Lwpr(self.lwpr.clone()), self.lwpr_hz, None),
                    Learner::Sogp => (
                        plan::Learner::Sogp(self.gp.clone()),
                        self.sogp_hz,
                        Some(self.hyper_hz),
                    ),
                };
                let (prior, init, fallback) = match init {
                    Init::Rbd => (Some(Prior::Rbd), plan::Init::Fresh, Prior::Rbd),
                    Init::Gravity => (Some(Prior::Gravity), plan::Init::Fresh, Prior::Gravity),
                    Init::Babbling => (None, plan::Init::Babbling, Prior::Rbd),
                };
                let mut c = ControllerSpec::new(Law::Learned(Box::new(Learned {
                    learner,
                    prior,
                    init,
                    update_hz,
                    background_hz,
                })))
                .with_fallback(Some(fallback));
                if spec.blend {
                    c.blend = Some(self.blend.clone().ok_or_else(|| {
                        ExperimentError::Config("a blended run without [blend] settings".into())
                    })?);
                }
                c
            }
        };
        let phases = spec
            .phases
            .iter()
            .map(|p| plan::Phase::cycles(usize::from(p.fast), p.cycles).payload(p.payload))
            .collect();
        Ok(plan::RunSpec {
            paths: spec.paths,
            ..plan::RunSpec::new(spec.label.clone(), controller, phases)
        })
    }

    fn result(record: RunRecord) -> RunResult {
        RunResult {
            label: record.label.clone(),
            joint_deg: record.cycles.cycles.clone(),
            task_mm: record.task_cycles_mm.clone(),
            phase_start: record.phases.iter().map(|p| p.first_cycle).collect(),
            paths: record.paths.clone(),
            updates: record.updates(),
            cycle_end_s: record.cycle_end_s.clone(),
            blend_weight: record.counters.mean_blend_weight(),
            ticks: Some(record.ticks),
            record,
        }
    }

    /// Makes one run.
    pub fn run(&self, spec: &RunSpec, seed: u64) -> Result<RunResult, ExperimentError> {
        let rig = self.rig();
        runner::run(&rig, &self.plan(spec)?, seed).map(Self::result)
    }

    /// Runs several specs on a bounded pool of threads (see [`super::pool`]; each run
    /// with its own seed stream, results in spec order and independent of the pool).
    pub fn run_all(&self, specs: &[RunSpec], seed: u64) -> Result<Vec<RunResult>, ExperimentError> {
        let rig = self.rig();
        let plans = specs
            .iter()
            .map(|s| self.plan(s))
            .collect::<Result<Vec<_>, _>>()?;
        Ok(runner::run_all(&rig, &plans, seed)?
            .into_iter()
            .map(Self::result)
            .collect())
    }

    /// Motor babbling on the plant under FF control with the erroneous model: the
    /// samples `([q, qd, qdd_d], v)` a learner would see, one per tick.
    pub fn babble(&self, traj: &JointTrajectory, seed: u64) -> Result<Samples, ExperimentError> {
        let rig = Rig {
            trajectories: vec![traj.clone()],
            tool_paths: vec![None],
            log: None,
            ..self.rig()
        };
        let spec = plan::RunSpec::new(
            "babbling",
            ControllerSpec::new(Law::Feedforward),
            vec![plan::Phase::cycles(0, 1).recording(Record {
                samples: true,
                ..Record::default()
            })],
        );
        let mut record = runner::run(&rig, &spec, seed)?;
        record.phases[0]
            .samples
            .take()
            .ok_or_else(|| ExperimentError::Failed {
                part: "plan",
                message: "the babbling run kept no samples".into(),
            })
    }
}
