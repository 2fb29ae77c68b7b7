//! Shared helpers: a closed loop of a controller and the simulator.
#![allow(dead_code)]

use invdyn_controller::*;
use invdyn_dynamics::Model;
use invdyn_sim::trajectory::JointTrajectory;
use invdyn_sim::{CoulombModel, Measurement, Plant, PlantConfig, SensorConfig, Sensors};

/// Runs `ticks` control periods of `ctl` on a plant of `plant_model` following `traj`
/// (ideal sensors, measured acceleration = the plant's). Returns the RMS joint error of
/// the last `eval` ticks per joint.
pub fn run(
    ctl: &mut Controller,
    plant_model: &Model,
    traj: &JointTrajectory,
    ticks: usize,
    eval: usize,
    start: Option<&[f64]>,
) -> Vec<f64> {
    let n = plant_model.dof();
    let cfg = PlantConfig {
        coulomb: CoulombModel::Off,
        ..PlantConfig::default()
    };
    let mut plant = Plant::new(plant_model.clone(), cfg).unwrap();
    let (q0, qd0, _) = traj.sample(0);
    plant.reset(start.unwrap_or(q0), qd0).unwrap();
    let mut sensors = Sensors::new(plant_model, 1e-3, SensorConfig::default()).unwrap();
    let mut m = Measurement::zeros(n);
    let mut u = vec![0.0; n];
    let mut sq = vec![0.0; n];
    for k in 0..ticks {
        sensors
            .measure(plant.q(), plant.qd(), plant.qdd(), &mut m)
            .unwrap();
        let (q, qd, qdd) = traj.sample(k);
        if k >= ticks - eval {
            for i in 0..n {
                sq[i] += (q[i] - m.q[i]).powi(2);
            }
        }
        ctl.tick(
            Reference { q, qd, qdd },
            Measured {
                q: &m.q,
                qd: &m.qd,
                qdd: &m.qdd,
            },
            &mut u,
        )
        .unwrap();
        plant.step(&u).unwrap();
    }
    sq.iter().map(|s| (s / eval as f64).sqrt()).collect()
}

/// A controller config with acceleration gains for `n` joints.
pub fn config(n: usize, omega: f64, zeta: f64) -> ControllerConfig {
    ControllerConfig {
        period_s: 1e-3,
        gains: Gains::from_natural_frequency(n, omega, zeta),
        fallback_gains: None,
        limits: vec![1e4; n],
        max_model_output: None,
        schedule: Schedule::default(),
    }
}
