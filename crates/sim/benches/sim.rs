#![allow(clippy::needless_range_loop)]
//! Simulation speed: 180 s of PUMA 560 at 1 kHz with RK4 under PD control (the
//! length of the thesis' longest training run), and one plant step.

use criterion::{Criterion, criterion_group, criterion_main};
use invdyn_dynamics::Model;
use invdyn_sim::trajectory::PersistentExcitation;
use invdyn_sim::{Plant, PlantConfig};

fn run(seconds: f64) -> f64 {
    let model = Model::load("puma560").unwrap();
    let pe = PersistentExcitation {
        a: vec![0.0, 0.8, -2.0, 0.0, 0.5, 0.0],
        b: vec![0.05, 0.05, 0.05, 0.1, 0.1, 0.1],
        w: 1.0,
        form: Default::default(),
    };
    let traj = pe.tabulate(1e-3, 2.0 * std::f64::consts::PI).unwrap();
    let mut plant = Plant::new(model, PlantConfig::default()).unwrap();
    plant.reset(traj.sample(0).0, traj.sample(0).1).unwrap();
    let (kp, kd) = (
        [2000.0, 4000.0, 2000.0, 200.0, 200.0, 100.0],
        [100.0, 200.0, 100.0, 10.0, 10.0, 5.0],
    );
    let mut tau = [0.0; 6];
    let ticks = (seconds * 1000.0) as usize;
    for k in 0..ticks {
        let (q, qd, _) = traj.sample(k);
        for i in 0..6 {
            tau[i] = kp[i] * (q[i] - plant.q()[i]) + kd[i] * (qd[i] - plant.qd()[i]);
        }
        plant.step(&tau).unwrap();
    }
    plant.q()[1]
}

fn bench(c: &mut Criterion) {
    let mut g = c.benchmark_group("sim");
    g.sample_size(10);
    g.bench_function("puma560_180s_rk4_pd", |b| {
        b.iter(|| std::hint::black_box(run(180.0)))
    });
    g.finish();
    let model = Model::load("puma560").unwrap();
    let mut plant = Plant::new(model, PlantConfig::default()).unwrap();
    plant.reset(&[0.1; 6], &[0.1; 6]).unwrap();
    c.bench_function("sim/puma560_step_rk4", |b| {
        b.iter(|| {
            plant
                .step(std::hint::black_box(&[0.0, 30.0, 5.0, 0.0, 0.0, 0.0]))
                .unwrap()
        })
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);
