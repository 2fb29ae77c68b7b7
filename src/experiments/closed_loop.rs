//! One closed loop of the experiments: plant, sensors, controller and a desired
//! trajectory, stepped at the control period, with the task-space tracking errors the
//! thesis reports (RMS end-effector position error in mm and orientation error in deg).

use invdyn_controller::{Controller, Measured, Reference};
use invdyn_dynamics::{Model, Workspace, forward_kinematics};
use invdyn_sim::trajectory::JointTrajectory;
use invdyn_sim::{Measurement, Plant, Sensors};

use super::ExperimentError;

/// Accumulated tracking errors of a stretch of a run.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Errors {
    /// Sum of squared position errors, m^2.
    pub pos_sq: f64,
    /// Sum of squared orientation errors, rad^2.
    pub ori_sq: f64,
    /// Samples.
    pub n: usize,
}

impl Errors {
    /// RMS end-effector position error, mm.
    pub fn rms_mm(&self) -> f64 {
        1e3 * (self.pos_sq / self.n.max(1) as f64).sqrt()
    }
    /// RMS orientation error, deg.
    pub fn rms_deg(&self) -> f64 {
        (self.ori_sq / self.n.max(1) as f64).sqrt().to_degrees()
    }
}

/// What one tick of a loop did, as its observer sees it after the plant has stepped.
pub struct Tick<'t> {
    /// The trajectory's sample index followed this tick.
    pub index: usize,
    /// Desired joint angles, velocities and accelerations.
    pub q_des: &'t [f64],
    /// Desired velocities.
    pub qd_des: &'t [f64],
    /// Desired accelerations.
    pub qdd_des: &'t [f64],
    /// The plant's joint angles the controller acted on (before the step).
    pub q_before: &'t [f64],
    /// What the controller saw.
    pub measured: &'t Measurement,
    /// The plant's joint angles after the step.
    pub q: &'t [f64],
    /// The plant's joint velocities after the step.
    pub qd: &'t [f64],
    /// The applied command.
    pub command: &'t [f64],
    /// The controller (its last prediction, latency and counters).
    pub controller: &'t Controller,
    /// Simulated time after the step, s.
    pub time: f64,
}

/// The loop's moving parts.
pub struct Loop<'a> {
    /// The true plant.
    pub plant: Plant,
    /// What the controller sees.
    pub sensors: Sensors,
    /// The controller.
    pub controller: Controller,
    /// The kinematic model used to measure task-space errors (the plant's own).
    pub kinematics: &'a Model,
    ws: Workspace,
    m: Measurement,
    u: Vec<f64>,
    before: Vec<f64>,
    /// Ticks run so far.
    pub ticks: u64,
}

impl<'a> Loop<'a> {
    /// Assembles a loop; the plant should already be reset to the trajectory's start.
    pub fn new(
        plant: Plant,
        sensors: Sensors,
        controller: Controller,
        kinematics: &'a Model,
    ) -> Self {
        let n = plant.dof();
        Self {
            ws: Workspace::new(kinematics),
            m: Measurement::zeros(n),
            u: vec![0.0; n],
            before: vec![0.0; n],
            plant,
            sensors,
            controller,
            kinematics,
            ticks: 0,
        }
    }

    /// Replaces the plant and sensors (and the kinematic model measuring the task
    /// errors), keeping the controller: as a new loop around the same controller.
    pub fn swap_plant(&mut self, plant: Plant, sensors: Sensors, kinematics: &'a Model) {
        self.ws = Workspace::new(kinematics);
        self.plant = plant;
        self.sensors = sensors;
        self.kinematics = kinematics;
        self.m = Measurement::zeros(self.plant.dof());
        self.u.fill(0.0);
    }

    /// What the controller saw on the last tick.
    pub fn measured(&self) -> &Measurement {
        &self.m
    }

    /// Runs `ticks` periods following `traj` from its sample `offset`; accumulates the
    /// task-space errors when `measure` is set. `on_tick` sees every tick.
    pub fn run(
        &mut self,
        traj: &JointTrajectory,
        offset: usize,
        ticks: usize,
        measure: bool,
        mut on_tick: impl FnMut(&Tick<'_>),
    ) -> Result<Errors, ExperimentError> {
        let mut e = Errors::default();
        for k in 0..ticks {
            let (q, qd, qdd) = traj.sample(offset + k);
            self.sensors
                .measure(
                    self.plant.q(),
                    self.plant.qd(),
                    self.plant.qdd(),
                    &mut self.m,
                )
                .map_err(ExperimentError::sim)?;
            if measure {
                let want = forward_kinematics(self.kinematics, &mut self.ws, q)
                    .map_err(ExperimentError::dynamics)?;
                let got = forward_kinematics(self.kinematics, &mut self.ws, self.plant.q())
                    .map_err(ExperimentError::dynamics)?;
                e.pos_sq += (want.translation.vector - got.translation.vector).norm_squared();
                e.ori_sq += want.rotation.angle_to(&got.rotation).powi(2);
                e.n += 1;
            }
            self.controller
                .tick(
                    Reference { q, qd, qdd },
                    Measured {
                        q: &self.m.q,
                        qd: &self.m.qd,
                        qdd: &self.m.qdd,
                    },
                    &mut self.u,
                )
                .map_err(ExperimentError::control)?;
            self.before.copy_from_slice(self.plant.q());
            self.plant.step(&self.u).map_err(ExperimentError::sim)?;
            on_tick(&Tick {
                index: offset + k,
                q_des: q,
                qd_des: qd,
                qdd_des: qdd,
                q_before: &self.before,
                measured: &self.m,
                q: self.plant.q(),
                qd: self.plant.qd(),
                command: &self.u,
                controller: &self.controller,
                time: self.plant.time(),
            });
            self.ticks += 1;
        }
        Ok(e)
    }
}
