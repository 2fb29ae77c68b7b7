//! Simulates the PUMA 560 tracking a persistently exciting trajectory (4.2) under PD
//! control for a few seconds and writes an MCAP log.
//!
//! ```text
//! cargo run --release -p invdyn-sim --example pd_log -- out.mcap [seconds]
//! ```
//!
//! Channels: `/desired` (q, qd, qdd), `/measured` (q, qd, qdd), `/command` (tau).
#![allow(clippy::needless_range_loop)]

use std::path::PathBuf;

use invdyn_dynamics::Model;
use invdyn_sim::trajectory::PersistentExcitation;
use invdyn_sim::{McapLog, Measurement, Plant, PlantConfig, SensorConfig, Sensors};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let path = PathBuf::from(args.next().unwrap_or_else(|| "pd_log.mcap".into()));
    let seconds: f64 = args.next().map(|s| s.parse()).transpose()?.unwrap_or(2.0);
    let model = Model::load("puma560")?;
    let pe = PersistentExcitation {
        a: vec![0.0, 0.8, -2.0, 0.0, 0.5, 0.0],
        b: vec![0.05, 0.05, 0.05, 0.1, 0.1, 0.1],
        w: 1.0,
        form: Default::default(),
    };
    let traj = pe.tabulate(1e-3, seconds)?;
    let mut plant = Plant::new(model.clone(), PlantConfig::default())?;
    plant.reset(traj.sample(0).0, traj.sample(0).1)?;
    let mut sensors = Sensors::new(&model, 1e-3, SensorConfig::default())?;
    let mut log = McapLog::create(&path)?;
    let desired = log.add_channel("/desired", &["q", "qd", "qdd"])?;
    let measured = log.add_channel("/measured", &["q", "qd", "qdd"])?;
    let command = log.add_channel("/command", &["tau"])?;
    let mut m = Measurement::zeros(6);
    let (kp, kd) = (
        [2000.0, 4000.0, 2000.0, 200.0, 200.0, 100.0],
        [100.0, 200.0, 100.0, 10.0, 10.0, 5.0],
    );
    let mut tau = [0.0; 6];
    for k in 0..traj.len() {
        let t = plant.time();
        sensors.measure(plant.q(), plant.qd(), plant.qdd(), &mut m)?;
        let (q, qd, qdd) = traj.sample(k);
        for i in 0..6 {
            tau[i] = kp[i] * (q[i] - m.q[i]) + kd[i] * (qd[i] - m.qd[i]); // (2.30)
        }
        plant.step(&tau)?;
        log.write(desired, t, &[q, qd, qdd])?;
        log.write(measured, t, &[&m.q, &m.qd, &m.qdd])?;
        log.write(command, t, &[plant.applied()])?;
    }
    let n = log.messages();
    log.finish()?;
    println!("wrote {} ({n} messages, {seconds} s)", path.display());
    Ok(())
}
