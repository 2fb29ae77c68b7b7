//! Simulates the PUMA 560 tracking a persistently exciting trajectory (4.2) under PD
//! control for a few seconds and writes an MCAP log.
//!
//! ```text
//! cargo run --release -p invdyn-sim --example pd_log -- out.mcap [seconds] [runs] [--uncompressed]
//! ```
//!
//! Channels: `/desired` (q, qd, qdd), `/measured` (q, qd, qdd), `/command` (tau).
//! With `runs` > 1 the log holds that many runs one after the other in log time (run `i`
//! with the PD gains divided by `i + 1`, labelled `PD/<i + 1>`), each segment started by a
//! `run` Metadata record ([`McapLog::mark_run`]). `--uncompressed` stores plain chunks.
#![allow(clippy::needless_range_loop)]

use std::path::PathBuf;

use invdyn_dynamics::Model;
use invdyn_sim::trajectory::PersistentExcitation;
use invdyn_sim::{LogCompression, McapLog, Measurement, Plant, PlantConfig, SensorConfig, Sensors};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let (flags, mut args): (Vec<String>, Vec<String>) =
        std::env::args().skip(1).partition(|a| a.starts_with("--"));
    let compression = match flags.as_slice() {
        [] => LogCompression::Zstd,
        [f] if f == "--uncompressed" => LogCompression::None,
        other => return Err(format!("unknown options {other:?}").into()),
    };
    args.reverse();
    let path = PathBuf::from(args.pop().unwrap_or_else(|| "pd_log.mcap".into()));
    let seconds: f64 = args.pop().map(|s| s.parse()).transpose()?.unwrap_or(2.0);
    let runs: usize = args.pop().map(|s| s.parse()).transpose()?.unwrap_or(1);
    if runs == 0 || !args.is_empty() {
        return Err("usage: pd_log OUT [SECONDS] [RUNS >= 1] [--uncompressed]".into());
    }
    let model = Model::load("puma560")?;
    let pe = PersistentExcitation {
        a: vec![0.0, 0.8, -2.0, 0.0, 0.5, 0.0],
        b: vec![0.05, 0.05, 0.05, 0.1, 0.1, 0.1],
        w: 1.0,
        form: Default::default(),
    };
    let traj = pe.tabulate(1e-3, seconds)?;
    let mut log = McapLog::create_with_compression(&path, compression)?;
    let desired = log.add_channel("/desired", &["q", "qd", "qdd"])?;
    let measured = log.add_channel("/measured", &["q", "qd", "qdd"])?;
    let command = log.add_channel("/command", &["tau"])?;
    let mut m = Measurement::zeros(6);
    let mut tau = [0.0; 6];
    // Log time of the next message: the runs follow one another.
    let mut offset = 0.0;
    for run in 0..runs {
        let scale = 1.0 / (run + 1) as f64;
        let (kp, kd) = (
            [2000.0, 4000.0, 2000.0, 200.0, 200.0, 100.0].map(|k| k * scale),
            [100.0, 200.0, 100.0, 10.0, 10.0, 5.0].map(|k| k * scale),
        );
        let mut plant = Plant::new(model.clone(), PlantConfig::default())?;
        plant.reset(traj.sample(0).0, traj.sample(0).1)?;
        let mut sensors = Sensors::new(&model, 1e-3, SensorConfig::default())?;
        if runs > 1 {
            log.mark_run(&format!("PD/{}", run + 1), run, offset)?;
        }
        let mut t = offset;
        for k in 0..traj.len() {
            t = offset + plant.time();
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
        offset = t + 1e-3;
    }
    let n = log.messages();
    log.finish()?;
    println!(
        "wrote {} ({n} messages, {runs} x {seconds} s)",
        path.display()
    );
    Ok(())
}
