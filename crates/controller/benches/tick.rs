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

    // Learning every tick on a moving (PE-like) state: LWPR with the RBD prior, SOGP
    // (35 basis vectors, gravity prior) with hyperparameter steps as the budget allows.
    let prior = RbdPrior::new(model.clone(), Output::Torque).unwrap();
    let gprior = RbdPrior::new(model.gravity_only(), Output::Torque).unwrap();
    let mut lwpr = invdyn_lwpr::Lwpr::new(invdyn_lwpr::LwprConfig::default(), 18, 6).unwrap();
    lwpr.set_shared_prior(lwpr_prior(&prior));
    let mut sogp = invdyn_sogp::Sogp::new(
        invdyn_sogp::GpConfig {
            capacity: Some(35),
            ..Default::default()
        },
        18,
        6,
    )
    .unwrap();
    sogp.set_prior(Some(gp_prior(&gprior)));
    let states: Vec<[f64; 18]> = (0..4000)
        .map(|k| {
            let t = k as f64 * 1e-3;
            std::array::from_fn(|i| {
                let j = (i % 6) as f64;
                match i / 6 {
                    0 => [0.0, 0.8, -2.0, 0.0, 0.5, 0.0][i % 6] + 0.3 * (t * (1.0 + 0.2 * j)).sin(),
                    1 => 0.3 * (1.0 + 0.2 * j) * (t * (1.0 + 0.2 * j)).cos(),
                    _ => -0.3 * (1.0 + 0.2 * j).powi(2) * (t * (1.0 + 0.2 * j)).sin(),
                }
            })
        })
        .collect();
    let mut g = c.benchmark_group("tick_learning");
    for (name, law) in [
        (
            "lwpr_rbd_prior_update_every_tick",
            Law::Feedforward(Box::new(LwprModel::new(lwpr)) as Box<dyn InverseModel>),
        ),
        (
            "sogp35_gravity_prior_update_every_tick_plus_ncg",
            Law::Feedforward(Box::new(SogpModel::new(sogp))),
        ),
    ] {
        let mut ctl = controller(law);
        let mut u = [0.0; 6];
        let mut k = 0usize;
        g.bench_function(name, |b| {
            b.iter(|| {
                let s = &states[k % states.len()];
                k += 1;
                ctl.tick(
                    Reference {
                        q: &s[..6],
                        qd: &s[6..12],
                        qdd: &s[12..],
                    },
                    Measured {
                        q: &s[..6],
                        qd: &s[6..12],
                        qdd: &s[12..],
                    },
                    std::hint::black_box(&mut u),
                )
                .unwrap()
            })
        });
        let r = ctl.wall_report();
        eprintln!(
            "{name}: wall p50 {:.1} us, p99 {:.1} us, max {:.1} us over {} ticks; updates {}, background steps {}, deferred {}",
            r.p50_us,
            r.p99_us,
            r.max_us,
            r.ticks,
            ctl.counters().updates,
            ctl.counters().background_steps,
            r.deferred
        );
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
