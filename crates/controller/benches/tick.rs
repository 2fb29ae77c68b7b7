//! Tick latency of the PUMA 560 controllers at 1 kHz: computed torque with the rigid-body
//! model, feedforward, and adaptive computed torque updating its parameters every tick.

use criterion::{Criterion, criterion_group, criterion_main};
use invdyn_controller::*;
use invdyn_dynamics::Model;

fn controller(law: Law) -> Controller {
    let cfg = ControllerConfig {
        period_s: 1e-3,
        gains: Gains::from_natural_frequency(6, 20.0, 1.0),
        fallback_gains: None,
        limits: vec![300.0; 6],
        max_model_output: None,
        schedule: Schedule::default(),
    };
    Controller::new(cfg, law, None, Box::new(WallClock::default())).unwrap()
}

fn bench(c: &mut Criterion) {
    let model = Model::load("puma560").unwrap();
    let rbd = || Box::new(RbdModel::new(model.clone(), Output::Torque).unwrap());
    let q = [0.1, 0.7, -1.9, 0.2, 0.4, -0.3];
    let qd = [0.2; 6];
    let qdd = [0.5; 6];
    let mq = [0.11, 0.69, -1.91, 0.2, 0.41, -0.3];
    let mut g = c.benchmark_group("tick");
    let laws: Vec<(&str, Law)> = vec![
        ("pd", Law::Pd),
        ("computed_torque", Law::ComputedTorque(rbd())),
        ("feedforward", Law::Feedforward(rbd())),
        (
            "adaptive_every_tick",
            Law::Adaptive(Box::new(
                Adaptive::new(
                    model.clone(),
                    AdaptiveConfig {
                        update_every: 1,
                        ..Default::default()
                    },
                )
                .unwrap(),
            )),
        ),
    ];
    for (name, law) in laws {
        let mut ctl = controller(law);
        let mut u = [0.0; 6];
        g.bench_function(name, |b| {
            b.iter(|| {
                ctl.tick(
                    Reference {
                        q: &q,
                        qd: &qd,
                        qdd: &qdd,
                    },
                    Measured {
                        q: &mq,
                        qd: &qd,
                        qdd: &qdd,
                    },
                    std::hint::black_box(&mut u),
                )
                .unwrap()
            })
        });
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
