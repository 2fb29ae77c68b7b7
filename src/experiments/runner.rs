//! Carries out a [`RunSpec`] on a [`Rig`]: one closed loop (plant, sensors, controller)
//! through the run's phases, measuring what each phase asks for. The same code runs
//! every chapter's runs; the chapters only write plans and read records.
//!
//! Per tick, after the plant has stepped:
//! * the per-cycle RMS joint error (`q_des(k)` against the plant's `q` after the step)
//!   of every complete cycle; the cycle count restarts when a phase changes or restarts
//!   its trajectory (a partial cycle is dropped);
//! * where the rig has the trajectory's tool path, the per-cycle RMS tool position error
//!   along x, y, z against the next desired sample;
//! * in a phase with [`Record::task`], the RMS tool position and orientation error of
//!   the pose the controller acted on (`super::closed_loop::Errors`) and a trace;
//! * in a phase with [`Record::joints`], the per-joint RMS joint error and a trace;
//! * in a phase with [`Record::share`], `100 |f| / |tau|` (RMS over the phase): the
//!   share of the torque the desired motion needs (inverse dynamics of the current
//!   plant along the desired path) that the controller's model output `f` supplies.
//!
//! With the rig's [`super::run_log::LogSettings`], the run also keeps a decimated trace
//! of desired and measured state, command, prediction, learner statistics and latency
//! for the MCAP log ([`super::run_log`]).

use invdyn_controller::{Counters, TickReport, TrainingAcceleration};
use invdyn_dynamics::{Inertial, Workspace, forward_kinematics, inverse_dynamics};
use invdyn_sim::{Plant, SensorConfig, Sensors};
use nalgebra::Matrix3;

use super::ExperimentError;
use super::closed_loop::{Errors, Loop, Tick};
use super::cycles::{CycleErrors, CycleTrace};
use super::limits::DT;
use super::plan::{Length, PlantChange, Record, RunSpec, Start};
use super::rig::{Rig, Samples};
use super::run_log::RunTrace;

/// A tool path, m (every [`PATH_EVERY`]-th sample of a cycle).
pub type Path3 = Vec<[f64; 3]>;

/// A recorded tool path ([`RunSpec::paths`]) keeps every this-many-th sample of its cycle.
pub const PATH_EVERY: usize = 10;

/// What one phase measured.
#[derive(Debug, Clone, Default)]
pub struct PhaseRecord {
    /// Task-space errors ([`Record::task`]).
    pub task: Option<Errors>,
    /// Per-joint RMS joint error, deg ([`Record::joints`]).
    pub joints_deg: Option<Vec<f64>>,
    /// The trace of the phase's last cycle ([`Record::task`] or [`Record::joints`]).
    pub(crate) trace: Option<CycleTrace>,
    /// Share of the needed torque supplied by the model output, % ([`Record::share`]).
    pub share: Option<f64>,
    /// The training samples of the phase ([`Record::samples`]).
    pub samples: Option<Samples>,
    /// Index of the run's first cycle that belongs to this phase.
    pub first_cycle: usize,
    /// The controller's counters at the end of the phase.
    pub counters: Counters,
}

/// What a run measured.
#[derive(Debug, Clone)]
pub struct RunRecord {
    /// The spec's label.
    pub label: String,
    /// One record per phase.
    pub phases: Vec<PhaseRecord>,
    /// Per complete cycle, per joint RMS joint error, deg.
    pub(crate) cycles: CycleErrors,
    /// Per complete cycle, RMS tool position error along x, y, z, mm (where the rig has
    /// the tool path; one entry per entry of `cycles` then).
    pub task_cycles_mm: Vec<[f64; 3]>,
    /// Simulated time at the end of every complete cycle, s.
    pub cycle_end_s: Vec<f64>,
    /// Tool path of the first and the last cycle ([`RunSpec::paths`]).
    pub paths: Option<(Path3, Path3)>,
    /// The controller's counters at the end.
    pub counters: Counters,
    /// Tick statistics on the deterministic cost clock, and in wall time.
    pub ticks: (TickReport, TickReport),
    /// Ticks simulated.
    pub simulated_ticks: u64,
    /// The decimated trace for the MCAP log.
    pub trace: Option<RunTrace>,
}

impl RunRecord {
    /// Task error of cycle `k` with the thesis' average (mean of x, y, z), mm.
    pub fn task_row(&self, k: usize) -> [f64; 4] {
        let t = self.task_cycles_mm[k];
        [t[0], t[1], t[2], (t[0] + t[1] + t[2]) / 3.0]
    }

    /// The first cycle of phase `p`.
    pub fn first_of(&self, p: usize) -> usize {
        self.phases[p].first_cycle
    }

    /// The last cycle of phase `p`.
    pub fn last_of(&self, p: usize) -> usize {
        self.phases
            .get(p + 1)
            .map_or(self.cycles.cycles.len(), |s| s.first_cycle)
            - 1
    }

    /// Mean over joints of the per-cycle joint errors of cycle `k`, deg.
    pub fn joint_mean(&self, k: usize) -> f64 {
        let c = &self.cycles.cycles[k];
        c.iter().sum::<f64>() / c.len() as f64
    }

    /// Training samples the learner processed (learned or refused).
    pub fn updates(&self) -> u64 {
        self.counters.samples_learned + self.counters.refused
    }

    /// The task errors of phase `p` (a phase with [`Record::task`]).
    pub fn task(&self, p: usize) -> Result<Errors, ExperimentError> {
        self.phases
            .get(p)
            .and_then(|r| r.task)
            .ok_or_else(|| self.missing(p, "task errors"))
    }

    /// The per-joint errors of phase `p` (a phase with [`Record::joints`]), deg.
    pub fn joints(&self, p: usize) -> Result<&[f64], ExperimentError> {
        self.phases
            .get(p)
            .and_then(|r| r.joints_deg.as_deref())
            .ok_or_else(|| self.missing(p, "joint errors"))
    }

    fn missing(&self, p: usize, what: &str) -> ExperimentError {
        ExperimentError::Failed {
            part: "plan",
            message: format!("run `{}` phase {p} did not record {what}", self.label),
        }
    }
}

/// Samples reserved up front for [`Record::samples`] (more grow the vectors).
const MAX_RESERVED: usize = 1 << 20;

/// Ticks between two advances of the progress display.
const PROGRESS_CHUNK: usize = 10_000;

/// Ticks of a phase: whole cycles, or seconds divided by the rig's `--quick` divisor
/// (at least one tick).
pub fn phase_ticks(rig: &Rig, length: Length, cycle: usize) -> usize {
    match length {
        Length::Cycles(c) => c * cycle,
        Length::Seconds(s) => ((s / rig.scale) / DT).round().max(1.0) as usize,
        Length::Ticks(t) => t,
    }
}

/// What the tick observer accumulates in one phase.
struct PhaseState<'r> {
    record: Record,
    len: usize,
    joints_sq: Vec<f64>,
    joints_n: usize,
    trace: Option<CycleTrace>,
    num: f64,
    den: f64,
    tau: Vec<f64>,
    id_ws: Option<Workspace>,
    fk_ws: Workspace,
    tool_path: Option<&'r [nalgebra::Vector3<f64>]>,
    task_sq: [f64; 3],
    task_count: usize,
    samples: Option<Samples>,
    desired_acceleration: bool,
    error: Option<ExperimentError>,
}

/// Carries out `spec` on `rig` with the sensors seeded by `seed`.
pub fn run(rig: &Rig, spec: &RunSpec, seed: u64) -> Result<RunRecord, ExperimentError> {
    let plan_err = |m: String| ExperimentError::Failed {
        part: "plan",
        message: format!("run `{}`: {m}", spec.label),
    };
    let first = spec
        .phases
        .first()
        .ok_or_else(|| plan_err("has no phase".into()))?;
    for (i, p) in spec.phases.iter().enumerate() {
        if p.trajectory >= rig.trajectories.len() {
            return Err(plan_err(format!("phase {i} follows an unknown trajectory")));
        }
        if let PlantChange::Swap(c) = p.plant
            && c >= rig.plants.len()
        {
            return Err(plan_err(format!("phase {i} swaps to an unknown plant")));
        }
        if spec.paths && !matches!(p.length, Length::Cycles(_)) {
            return Err(plan_err(
                "records paths but a phase is not whole cycles".into(),
            ));
        }
    }
    let plant_model = rig
        .plants
        .get(spec.plant)
        .ok_or_else(|| plan_err("starts on an unknown plant".into()))?;
    let n = plant_model.dof();
    let sensors = |model: &invdyn_dynamics::Model| {
        Sensors::new(
            model,
            DT,
            SensorConfig {
                seed,
                ..rig.sensors.clone()
            },
        )
        .map_err(ExperimentError::sim)
    };
    let new_plant = |model: &invdyn_dynamics::Model, q: &[f64], qd: &[f64]| {
        let mut p = Plant::new(
            model.clone(),
            invdyn_sim::PlantConfig {
                dt: DT,
                ..rig.plant_config.clone()
            },
        )
        .map_err(ExperimentError::sim)?;
        p.reset(q, qd).map_err(ExperimentError::sim)?;
        Ok::<_, ExperimentError>(p)
    };
    let (q0, qd0, _) = rig.trajectories[first.trajectory].sample(0);
    let mut lp = Loop::new(
        new_plant(plant_model, q0, qd0)?,
        sensors(plant_model)?,
        rig.controller(&spec.controller)?,
        plant_model,
    );
    let mut out = RunRecord {
        label: spec.label.clone(),
        phases: Vec::with_capacity(spec.phases.len()),
        cycles: CycleErrors::new(1, n),
        task_cycles_mm: Vec::new(),
        cycle_end_s: Vec::new(),
        paths: None,
        counters: Counters::default(),
        ticks: (
            TickReport::new(&Default::default(), &Default::default(), DT, true),
            TickReport::new(&Default::default(), &Default::default(), DT, false),
        ),
        simulated_ticks: 0,
        trace: rig.log.as_ref().map(|s| RunTrace::new(n, s.every)),
    };
    let total_cycles: usize = spec
        .phases
        .iter()
        .map(|p| match p.length {
            Length::Cycles(c) => c,
            Length::Seconds(_) | Length::Ticks(_) => 0,
        })
        .sum();
    let (mut first_path, mut last_path) = (Vec::new(), Vec::new());
    let mut current: Option<usize> = None;
    let mut clock = 0usize;
    // Cycles closed so far (in the run's numbering) and in the accumulator.
    let mut cycles = CycleErrors::new(1, n);
    let mut all_cycles: Vec<Vec<f64>> = Vec::new();
    let mut cycle_no = 0usize;
    for phase in &spec.phases {
        let traj = &rig.trajectories[phase.trajectory];
        let len = traj.len();
        if current != Some(phase.trajectory) || phase.start == Start::Restart {
            clock = 0;
            all_cycles.append(&mut cycles.cycles);
            cycles = CycleErrors::new(len, n);
        }
        current = Some(phase.trajectory);
        let (qs, qds, _) = traj.sample(clock);
        match phase.plant {
            PlantChange::Keep => {}
            PlantChange::Reset => lp.plant.reset(qs, qds).map_err(ExperimentError::sim)?,
            PlantChange::Swap(c) => {
                let model = &rig.plants[c];
                lp.swap_plant(new_plant(model, qs, qds)?, sensors(model)?, model);
            }
        }
        match phase.payload {
            Some(m) if m > 0.0 => lp
                .plant
                .attach_payload(&Inertial {
                    mass: m,
                    com: rig.payload_site,
                    inertia: Matrix3::zeros(),
                })
                .map_err(ExperimentError::sim)?,
            Some(_) => lp.plant.detach_payload(),
            None => {}
        }
        if let Some(b) = &phase.blend {
            lp.controller
                .set_blend(b.clone())
                .map_err(ExperimentError::control)?;
        }
        lp.controller.set_learning(phase.learn);
        let ticks = phase_ticks(rig, phase.length, len);
        let rec = phase.record;
        let mut st = PhaseState {
            record: rec,
            len,
            joints_sq: vec![0.0; n],
            joints_n: 0,
            trace: (rec.task || rec.joints).then(|| CycleTrace::new(len, n)),
            num: 0.0,
            den: 0.0,
            tau: vec![0.0; n],
            id_ws: rec.share.then(|| Workspace::new(lp.kinematics)),
            fk_ws: Workspace::new(lp.kinematics),
            tool_path: rig
                .tool_paths
                .get(phase.trajectory)
                .and_then(|p| p.as_deref()),
            task_sq: [0.0; 3],
            task_count: 0,
            samples: rec.samples.then(|| {
                (
                    Vec::with_capacity(ticks.min(MAX_RESERVED)),
                    Vec::with_capacity(ticks.min(MAX_RESERVED)),
                )
            }),
            desired_acceleration: rig.acceleration == TrainingAcceleration::Desired,
            error: None,
        };
        let first_cycle = all_cycles.len() + cycles.cycles.len();
        let mut task = Errors::default();
        let mut done = 0;
        let label = &spec.label;
        rig.progress.message(label);
        while done < ticks {
            let chunk = PROGRESS_CHUNK.min(ticks - done);
            let kin = lp.kinematics;
            let e = lp.run(traj, clock, chunk, rec.task, |t: &Tick<'_>| {
                let closed_before = cycles.cycles.len();
                cycles.push(t.q_des, t.q);
                let closed = cycles.cycles.len() > closed_before;
                observe(&mut st, kin, t, &mut out.trace);
                // The tool path of the run's first and last cycle.
                if spec.paths && (cycle_no == 0 || cycle_no + 1 == total_cycles) {
                    let k = t.index % len;
                    if k.is_multiple_of(PATH_EVERY) {
                        match forward_kinematics(kin, &mut st.fk_ws, t.q) {
                            Ok(p) => {
                                let p = p.translation.vector;
                                if cycle_no == 0 {
                                    first_path.push([p.x, p.y, p.z]);
                                }
                                if cycle_no + 1 == total_cycles {
                                    last_path.push([p.x, p.y, p.z]);
                                }
                            }
                            Err(e) => st.error = Some(ExperimentError::dynamics(e)),
                        }
                    }
                }
                if closed {
                    out.cycle_end_s.push(t.time);
                    if st.tool_path.is_some() {
                        let c = st.task_count.max(1) as f64;
                        out.task_cycles_mm
                            .push(st.task_sq.map(|s| 1e3 * (s / c).sqrt()));
                        st.task_sq = [0.0; 3];
                        st.task_count = 0;
                    }
                    if let Some(tr) = &mut out.trace {
                        tr.cycle(cycles.cycles.last().map_or(&[][..], |c| c));
                    }
                    cycle_no += 1;
                }
            })?;
            if let Some(e) = st.error.take() {
                return Err(e);
            }
            task.pos_sq += e.pos_sq;
            task.ori_sq += e.ori_sq;
            task.n += e.n;
            clock += chunk;
            done += chunk;
            rig.progress.inc(chunk as u64);
        }
        out.simulated_ticks += ticks as u64;
        out.phases.push(PhaseRecord {
            task: rec.task.then_some(task),
            joints_deg: rec.joints.then(|| {
                st.joints_sq
                    .iter()
                    .map(|s| (s / st.joints_n.max(1) as f64).sqrt().to_degrees())
                    .collect()
            }),
            trace: st.trace,
            share: rec
                .share
                .then(|| 100.0 * (st.num / st.den.max(1e-300)).sqrt()),
            samples: st.samples,
            first_cycle,
            counters: *lp.controller.counters(),
        });
    }
    all_cycles.append(&mut cycles.cycles);
    out.cycles.cycles = all_cycles;
    if spec.paths {
        out.paths = Some((first_path, last_path));
    }
    out.counters = *lp.controller.counters();
    out.ticks = (lp.controller.report(), lp.controller.wall_report());
    Ok(out)
}

/// The per-tick measurements of a phase.
fn observe(
    st: &mut PhaseState<'_>,
    kin: &invdyn_dynamics::Model,
    t: &Tick<'_>,
    trace: &mut Option<RunTrace>,
) {
    let n = t.q.len();
    if let Some(path) = st.tool_path {
        match forward_kinematics(kin, &mut st.fk_ws, t.q) {
            Ok(p) => {
                // The plant has stepped: compare with the next desired sample.
                let p = p.translation.vector;
                let want = path[(t.index % st.len + 1) % st.len];
                for a in 0..3 {
                    st.task_sq[a] += (p[a] - want[a]).powi(2);
                }
                st.task_count += 1;
            }
            Err(e) => st.error = Some(ExperimentError::dynamics(e)),
        }
    }
    if st.record.joints {
        for i in 0..n {
            st.joints_sq[i] += (t.q_des[i] - t.q[i]).powi(2);
        }
        st.joints_n += 1;
        if let Some(tr) = &mut st.trace
            && let Some(slot) = tr.slot(t.index)
        {
            tr.set_joints(slot, t.q_des, t.q);
        }
    }
    if st.record.task
        && let Some(tr) = &mut st.trace
        && let Some(slot) = tr.slot(t.index)
    {
        // The state the controller acted on (as the task errors use).
        tr.set_joints(slot, t.q_des, t.q_before);
        let want = forward_kinematics(kin, &mut st.fk_ws, t.q_des).map(|p| p.translation.vector);
        let got = forward_kinematics(kin, &mut st.fk_ws, t.q_before).map(|p| p.translation.vector);
        match (want, got) {
            (Ok(w), Ok(g)) => tr.set_path(slot, &w, &g),
            (Err(e), _) | (_, Err(e)) => st.error = Some(ExperimentError::dynamics(e)),
        }
    }
    if st.record.share
        && let Some(ws) = &mut st.id_ws
    {
        match inverse_dynamics(kin, ws, t.q_des, t.qd_des, t.qdd_des, &mut st.tau) {
            Ok(()) => {
                st.num += t.controller.prediction().iter().map(|v| v * v).sum::<f64>();
                st.den += st.tau.iter().map(|v| v * v).sum::<f64>();
            }
            Err(e) => st.error = Some(ExperimentError::dynamics(e)),
        }
    }
    if let Some((xs, ys)) = &mut st.samples {
        let mut x = Vec::with_capacity(3 * n);
        x.extend_from_slice(&t.measured.q);
        x.extend_from_slice(&t.measured.qd);
        x.extend_from_slice(if st.desired_acceleration {
            t.qdd_des
        } else {
            &t.measured.qdd
        });
        xs.push(x);
        ys.push(t.command.to_vec());
    }
    if let Some(tr) = trace {
        tr.tick(t);
    }
}

/// Runs several specs on the bounded pool of [`super::pool`], each with its own seed
/// (`seed + i`); results in spec order, independent of the pool's size.
pub fn run_all(rig: &Rig, specs: &[RunSpec], seed: u64) -> Result<Vec<RunRecord>, ExperimentError> {
    let jobs: Vec<_> = specs
        .iter()
        .enumerate()
        .map(|(i, spec)| move || run(rig, spec, seed.wrapping_add(i as u64)))
        .collect();
    super::pool::in_parallel("a run", jobs)
}
