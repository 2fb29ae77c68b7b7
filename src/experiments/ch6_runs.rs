//! The moving parts of the chapter-6 experiments: the CRS A460 wrist-centre plant under
//! motor-voltage control with quantised encoders, one controller per run (PD, FF, CT or a
//! learner with its initialisation), and a run as a sequence of phases (so many cycles of
//! a figure-8, with or without a payload) measured cycle by cycle.
//!
//! Every run is self-contained and seeded, so runs go on a bounded pool of threads and
//! the results do not depend on scheduling or on the pool's size.

use std::sync::Arc;

use invdyn_controller::{
    Blend, Controller, ControllerConfig, Gains, InverseModel, Law, LwprModel, Output, RbdModel,
    RbdPrior, Schedule, SogpModel, TickReport, TrainingAcceleration, gp_prior, lwpr_prior,
};
use invdyn_dynamics::{Inertial, Model, Workspace, forward_kinematics};
use invdyn_lwpr::{Lwpr, LwprConfig};
use invdyn_sim::trajectory::JointTrajectory;
use invdyn_sim::{Actuation, Plant, PlantConfig, SensorConfig, Sensors};
use invdyn_sogp::{GpConfig, Sogp};
use nalgebra::{DMatrix, Vector3};

use super::ExperimentError;
use super::closed_loop::Loop;
use super::cycles::CycleErrors;
use super::progress::Progress;
use super::setup::learning_clock;

/// The control period of the CRS loop: [`limits::DT`], 1 ms (the Wincon minimum).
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
pub type Samples = (Vec<Vec<f64>>, Vec<Vec<f64>>);

/// A wrist-centre path, m.
pub type Path3 = Vec<[f64; 3]>;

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

fn control(e: invdyn_controller::ControlError) -> ExperimentError {
    ExperimentError::control(e)
}

impl Bench {
    fn plant(&self) -> Result<Plant, ExperimentError> {
        Plant::new(
            self.plant.clone(),
            PlantConfig {
                dt: DT,
                actuation: Actuation::Voltage,
                ..PlantConfig::default()
            },
        )
        .map_err(ExperimentError::sim)
    }

    fn limits(&self) -> Vec<f64> {
        self.plant
            .joints()
            .iter()
            .map(|j| j.motor.map_or(f64::INFINITY, |m| m.v_max))
            .collect()
    }

    fn rbd(&self, gravity: bool) -> Result<RbdModel, ExperimentError> {
        let m = if gravity {
            self.model.gravity_only()
        } else {
            self.model.clone()
        };
        RbdModel::new(m, Output::Voltage).map_err(control)
    }

    fn learner(
        &self,
        learner: Learner,
        init: Init,
    ) -> Result<Box<dyn InverseModel>, ExperimentError> {
        let n = self.plant.dof();
        let prior = match init {
            Init::Rbd => Some(RbdPrior::new(self.model.clone(), Output::Voltage).map_err(control)?),
            Init::Gravity => {
                Some(RbdPrior::new(self.model.gravity_only(), Output::Voltage).map_err(control)?)
            }
            Init::Babbling => None,
        };
        let data = match init {
            Init::Babbling => Some(self.babbling.clone().ok_or_else(|| {
                ExperimentError::Config("babbling initialisation without babbling data".into())
            })?),
            _ => None,
        };
        Ok(match learner {
            Learner::Lwpr => {
                let mut l =
                    Lwpr::new(self.lwpr.clone(), 3 * n, n).map_err(ExperimentError::learner)?;
                if let Some(p) = &prior {
                    l.set_shared_prior(lwpr_prior(p));
                }
                if let Some(d) = data {
                    for (x, y) in d.0.iter().zip(&d.1) {
                        l.update(x, y).map_err(ExperimentError::learner)?;
                    }
                }
                Box::new(LwprModel::new(l))
            }
            Learner::Sogp => {
                let mut s =
                    Sogp::new(self.gp.clone(), 3 * n, n).map_err(ExperimentError::learner)?;
                if let Some(p) = &prior {
                    s.set_prior(Some(gp_prior(p)));
                }
                if let Some(d) = data {
                    let every = self.sogp_babbling_every.max(1);
                    let rows: Vec<usize> = (0..d.0.len()).step_by(every).collect();
                    let x = DMatrix::from_fn(rows.len(), 3 * n, |r, c| d.0[rows[r]][c]);
                    let y = DMatrix::from_fn(rows.len(), n, |r, c| d.1[rows[r]][c]);
                    s.fit(&x, &y).map_err(ExperimentError::learner)?;
                }
                Box::new(SogpModel::new(s))
            }
        })
    }

    fn controller(&self, ctl: Ctl, blend: bool) -> Result<Controller, ExperimentError> {
        let (law, gains, update_hz, background_hz): (Law, Gains, Option<f64>, Option<f64>) =
            match ctl {
                Ctl::Pd => (Law::Pd, self.gains_v.clone(), None, None),
                Ctl::Ff => (
                    Law::Feedforward(Box::new(self.rbd(false)?)),
                    self.gains_v.clone(),
                    None,
                    None,
                ),
                Ctl::Ct => (
                    Law::ComputedTorque(Box::new(self.rbd(false)?)),
                    self.gains_ct.clone(),
                    None,
                    None,
                ),
                Ctl::Learned(l, init) => {
                    let (u, b) = match l {
                        Learner::Lwpr => (self.lwpr_hz, None),
                        Learner::Sogp => (self.sogp_hz, Some(self.hyper_hz)),
                    };
                    (
                        Law::Feedforward(self.learner(l, init)?),
                        self.gains_v.clone(),
                        Some(u),
                        b,
                    )
                }
            };
        let fallback: Option<Box<dyn InverseModel>> = match ctl {
            Ctl::Learned(_, Init::Gravity) => Some(Box::new(self.rbd(true)?)),
            Ctl::Learned(..) => Some(Box::new(self.rbd(false)?)),
            _ => None,
        };
        let config = ControllerConfig {
            period_s: DT,
            fallback_gains: matches!(ctl, Ctl::Ct).then(|| self.gains_v.clone()),
            gains,
            limits: self.limits(),
            max_model_output: None,
            schedule: Schedule {
                update_hz,
                background_hz,
                // (6.2): the learned map is (q, qd, qdd_d) -> v_m.
                acceleration: TrainingAcceleration::Desired,
                envelope: Some(super::setup::training_envelope(&self.model)),
                blend: if blend {
                    Some(self.blend.clone().ok_or_else(|| {
                        ExperimentError::Config("a blended run without [blend] settings".into())
                    })?)
                } else {
                    None
                },
                ..Schedule::default()
            },
        };
        Controller::new(config, law, fallback, learning_clock()).map_err(control)
    }

    fn payload(&self, mass: f64) -> Inertial {
        Inertial {
            mass,
            com: self.flange,
            inertia: nalgebra::Matrix3::zeros(),
        }
    }

    /// A closed loop with `ctl`, the plant in the state of `traj`'s first sample, and
    /// the sensors seeded with `seed`.
    fn new_loop(
        &self,
        ctl: Ctl,
        blend: bool,
        traj: &JointTrajectory,
        seed: u64,
    ) -> Result<Loop<'_>, ExperimentError> {
        let mut plant = self.plant()?;
        let (q0, qd0, _) = traj.sample(0);
        plant.reset(q0, qd0).map_err(ExperimentError::sim)?;
        let sensors = Sensors::new(
            &self.plant,
            DT,
            SensorConfig {
                seed,
                ..self.sensors.clone()
            },
        )
        .map_err(ExperimentError::sim)?;
        Ok(Loop::new(
            plant,
            sensors,
            self.controller(ctl, blend)?,
            &self.plant,
        ))
    }

    /// Makes one run.
    pub fn run(&self, spec: &RunSpec, seed: u64) -> Result<RunResult, ExperimentError> {
        let n = self.plant.dof();
        let mut lp = self.new_loop(spec.ctl, spec.blend, &self.slow, seed)?;
        let mut ws = Workspace::new(&self.plant);
        let mut out = RunResult {
            label: spec.label.clone(),
            joint_deg: Vec::new(),
            task_mm: Vec::new(),
            phase_start: Vec::new(),
            paths: None,
            updates: 0,
            cycle_end_s: Vec::new(),
            blend_weight: None,
            ticks: None,
        };
        let total: usize = spec.phases.iter().map(|p| p.cycles).sum();
        let mut first_path = Vec::new();
        let mut last_path = Vec::new();
        let mut cycle_no = 0;
        for phase in &spec.phases {
            out.phase_start.push(out.task_mm.len());
            if phase.payload > 0.0 {
                lp.plant
                    .attach_payload(&self.payload(phase.payload))
                    .map_err(ExperimentError::sim)?;
            } else {
                lp.plant.detach_payload();
            }
            let (traj, path) = if phase.fast {
                (&self.fast, &self.fast_path)
            } else {
                (&self.slow, &self.slow_path)
            };
            let len = traj.len();
            let mut joints = CycleErrors::new(len, n);
            for _ in 0..phase.cycles {
                let record = spec.paths && (cycle_no == 0 || cycle_no + 1 == total);
                let mut task_sq = [0.0; 3];
                let mut k = 0usize;
                let mut err: Option<ExperimentError> = None;
                let mut trace = Vec::new();
                lp.run(traj, 0, len, false, |_, qd, q, _| {
                    joints.push(qd, q);
                    match forward_kinematics(&self.plant, &mut ws, q) {
                        Ok(t) => {
                            // The plant has stepped: compare with the next desired sample.
                            let p = t.translation.vector;
                            let want = path[(k + 1) % len];
                            for a in 0..3 {
                                task_sq[a] += (p[a] - want[a]).powi(2);
                            }
                            if record && k.is_multiple_of(10) {
                                trace.push([p.x, p.y, p.z]);
                            }
                        }
                        Err(e) => err = Some(ExperimentError::dynamics(e)),
                    }
                    k += 1;
                })?;
                if let Some(e) = err {
                    return Err(e);
                }
                if record {
                    if cycle_no == 0 {
                        first_path = trace.clone();
                    }
                    if cycle_no + 1 == total {
                        last_path = trace;
                    }
                }
                self.progress.inc(len as u64);
                out.task_mm
                    .push(task_sq.map(|s| 1e3 * (s / len as f64).sqrt()));
                out.cycle_end_s.push(lp.plant.time());
                cycle_no += 1;
            }
            out.joint_deg.extend(joints.cycles);
        }
        if spec.paths {
            out.paths = Some((first_path, last_path));
        }
        let c = lp.controller.counters();
        out.updates = c.samples_learned + c.refused;
        out.blend_weight = c.mean_blend_weight();
        out.ticks = Some((lp.controller.report(), lp.controller.wall_report()));
        Ok(out)
    }

    /// Runs several specs on a bounded pool of threads (see [`super::pool`]; each run
    /// with its own seed stream, results in spec order and independent of the pool).
    pub fn run_all(&self, specs: &[RunSpec], seed: u64) -> Result<Vec<RunResult>, ExperimentError> {
        let jobs: Vec<_> = specs
            .iter()
            .enumerate()
            .map(|(i, spec)| move || self.run(spec, seed.wrapping_add(i as u64)))
            .collect();
        super::pool::in_parallel("a run", jobs)
    }

    /// Motor babbling on the plant under FF control with the erroneous model: the
    /// samples `([q, qd, qdd_d], v)` a learner would see, one per tick.
    pub fn babble(&self, traj: &JointTrajectory, seed: u64) -> Result<Samples, ExperimentError> {
        let n = self.plant.dof();
        let mut lp = self.new_loop(Ctl::Ff, false, traj, seed)?;
        let mut xs = Vec::with_capacity(traj.len());
        let mut ys = Vec::with_capacity(traj.len());
        for k in 0..traj.len() {
            let mut v = Vec::new();
            lp.run(traj, k, 1, false, |_, _, _, u| v = u.to_vec())?;
            let m = lp.measured();
            let mut x = Vec::with_capacity(3 * n);
            x.extend_from_slice(&m.q);
            x.extend_from_slice(&m.qd);
            x.extend_from_slice(traj.sample(k).2);
            xs.push(x);
            ys.push(v);
        }
        self.progress.inc(traj.len() as u64);
        Ok((xs, ys))
    }
}
