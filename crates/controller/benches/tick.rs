//! Tick latency of the PUMA 560 controllers at 1 kHz: computed torque with the rigid-body
//! model, feedforward, and adaptive computed torque updating its parameters every tick;
//! then learned feedforward learning one sample every tick (LWPR with the RBD prior, also
//! with the confidence blend on; SOGP with the gravity prior and hyperparameter steps as
//! the budget allows).
//!
//! A latency is only meaningful for work that was done: after each learning bench the
//! samples learned, deferred and dropped are printed, and once all of them have run the
//! bench panics, naming each, if more than 1 % of the samples that entered a queue were
//! not learned (dropped, or still waiting), instead of reporting the fast p99 of a
//! controller that did not learn. A bench left out by a criterion filter is not checked.
//! Beside the wall-clock latencies the benches print each tick's CPU time on its
//! thread (`CLOCK_THREAD_CPUTIME_ID`), which leaves out the time the thread was
//! preempted: the work a tick did, apart from the machine's jitter.
//!
//! `tick_closed_loop/sogp35_hyperparameters_learned_in_5s` closes the loop: the
//! simulated PUMA 560 at 1 kHz tracks a multi-sine with feedforward from a 35-BV SOGP on
//! the gravity prior, which learns a sample at 100 Hz (chapter 5's rate) and takes one
//! bounded hyperparameter step every tick (window 50, NCG runs of 10 iterations with
//! at most 3 secant steps, steps of 200000 flops). Every 5 s of simulated time a run ends and starts afresh;
//! each run's tick latencies, overruns and samples learned are printed with the
//! optimisations each output finished and swapped in, and the bench panics if in some
//! run an output finished none within its 5 s, or samples went unlearned.

use criterion::{Criterion, criterion_group, criterion_main};
use invdyn_controller::*;
use invdyn_dynamics::Model;

fn controller(law: Law) -> Controller {
    controller_with(law, Schedule::default(), None)
}

fn controller_with(
    law: Law,
    schedule: Schedule,
    fallback: Option<Box<dyn InverseModel>>,
) -> Controller {
    let cfg = ControllerConfig {
        period_s: 1e-3,
        gains: Gains::from_natural_frequency(6, 20.0, 1.0),
        fallback_gains: None,
        limits: vec![300.0; 6],
        max_model_output: None,
        schedule,
    };
    Controller::new(cfg, law, fallback, Box::new(WallClock::default())).unwrap()
}

/// CPU time of the calling thread, ns.
fn thread_cpu_ns() -> u64 {
    let mut t = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: `t` is a valid, writable timespec; the clock id is a constant of libc.
    unsafe { libc::clock_gettime(libc::CLOCK_THREAD_CPUTIME_ID, &mut t) };
    t.tv_sec as u64 * 1_000_000_000 + t.tv_nsec as u64
}

/// Per-tick CPU times; `summary` gives p50, p99 and max in us.
#[derive(Default)]
struct CpuTimes(Vec<u64>);

impl CpuTimes {
    fn summary(&self) -> String {
        if self.0.is_empty() {
            return String::new();
        }
        let mut v = self.0.clone();
        v.sort_unstable();
        let q = |p: f64| v[((v.len() - 1) as f64 * p).round() as usize] as f64 * 1e-3;
        format!(
            "; cpu p50 {:.1} us, p99 {:.1} us, max {:.1} us",
            q(0.5),
            q(0.99),
            q(1.0)
        )
    }
}

/// Most of the enqueued samples that may go unlearned (dropped or still queued) before
/// a learning bench refuses to report its latency.
const MAX_NOT_LEARNED: f64 = 0.01;

/// Prints what a learning bench did; the reason to refuse its latency if it did not
/// learn what it was given.
fn check_learned(name: &str, ctl: &Controller, cpu: &CpuTimes) -> Option<String> {
    let r = ctl.wall_report();
    let c = ctl.counters();
    if c.ticks == 0 {
        // Left out by a criterion filter: nothing ran, nothing to check.
        return None;
    }
    eprintln!(
        "{name}: wall p50 {:.1} us, p99 {:.1} us, max {:.1} us over {} ticks; samples enqueued {}, learned {}, refused {}, deferred {} (ticks), dropped {}; background steps run {}, deferred {}, dropped {}; overruns {}{}{}",
        r.p50_us,
        r.p99_us,
        r.max_us,
        r.ticks,
        c.samples_enqueued,
        c.samples_learned,
        c.refused,
        c.samples_deferred,
        c.samples_dropped,
        c.background_steps,
        c.background_deferred,
        c.background_dropped,
        r.overruns,
        c.mean_blend_weight()
            .map_or(String::new(), |w| format!("; mean blend weight {w:.3}")),
        cpu.summary(),
    );
    let not = c.samples_not_learned();
    let share = not as f64 / c.samples_enqueued.max(1) as f64;
    (c.samples_enqueued == 0 || share > MAX_NOT_LEARNED).then(|| format!(
        "{name}: {not} of {} samples due with every-tick updates were NOT learned ({:.1} %: {} dropped, the rest still queued; {} ticks deferred an update). \
         Its latency (p99 {:.1} us) is the cost of not learning, not of learning: \
         refusing to report it.",
        c.samples_enqueued,
        100.0 * share,
        c.samples_dropped,
        c.samples_deferred,
        r.p99_us,
    ))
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
    // Every tick's sample is due at once (1 kHz updates).
    let every_tick = Schedule {
        update_hz: Some(1000.0),
        ..Schedule::default()
    };
    let blended = Schedule {
        blend: Some(Blend {
            scale: vec![5.0, 5.0, 5.0, 0.5, 0.5, 0.5],
        }),
        ..every_tick.clone()
    };
    type Prior = Option<Box<dyn InverseModel>>;
    let runs: Vec<(&str, Law, Schedule, Prior)> = vec![
        (
            "lwpr_rbd_prior_update_every_tick",
            Law::Feedforward(Box::new(LwprModel::new(lwpr.clone()))),
            every_tick.clone(),
            None,
        ),
        (
            "lwpr_rbd_prior_update_every_tick_blended",
            Law::Feedforward(Box::new(LwprModel::new(lwpr))),
            blended,
            Some(rbd()),
        ),
        (
            "sogp35_gravity_prior_update_every_tick_plus_ncg",
            Law::Feedforward(Box::new(SogpModel::new(sogp))),
            every_tick,
            None,
        ),
    ];
    let mut failures = Vec::new();
    for (name, law, schedule, fallback) in runs {
        let mut ctl = controller_with(law, schedule, fallback);
        let mut u = [0.0; 6];
        let mut k = 0usize;
        let mut cpu = CpuTimes(Vec::with_capacity(1 << 21));
        g.bench_function(name, |b| {
            b.iter(|| {
                let s = &states[k % states.len()];
                k += 1;
                let c0 = thread_cpu_ns();
                let r = ctl.tick(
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
                );
                if cpu.0.len() < cpu.0.capacity() {
                    cpu.0.push(thread_cpu_ns() - c0);
                }
                r.unwrap()
            })
        });
        failures.extend(check_learned(name, &ctl, &cpu));
    }
    g.finish();
    // Every learning bench has run and printed its counts; now fail loudly.
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

/// Simulated time of one closed-loop run, in ticks of 1 ms.
const RUN_TICKS: usize = 5000;

/// The reference at time `t`: a multi-sine of every joint about a mid-range
/// configuration (as in the workspace test `gp_learning_at_control_rate`).
fn multi_sine(t: f64, q: &mut [f64; 6], qd: &mut [f64; 6], qdd: &mut [f64; 6]) {
    let centre = [0.0, 0.6, -2.4, 0.0, 0.8, 0.0];
    for i in 0..6 {
        (q[i], qd[i], qdd[i]) = (centre[i], 0.0, 0.0);
        for (a, w) in [(0.35, 0.9 + 0.23 * i as f64), (0.15, 2.1 + 0.31 * i as f64)] {
            let p = 0.7 * i as f64;
            q[i] += a * (w * t + p).sin();
            qd[i] += a * w * (w * t + p).cos();
            qdd[i] -= a * w * w * (w * t + p).sin();
        }
    }
}

/// One closed-loop run: the plant, the learning controller and the tick reached.
struct Run {
    plant: invdyn_sim::Plant,
    ctl: Controller,
    k: usize,
    cpu: CpuTimes,
}

impl Run {
    fn new(model: &Model) -> Self {
        let gravity = RbdPrior::new(model.gravity_only(), Output::Torque).unwrap();
        let cfg = invdyn_sogp::GpConfig {
            capacity: Some(35),
            window: Some(50),
            max_iterations: 10,
            line_search_iterations: 3,
            // Twice the default step: nine ticks in ten learn no sample at 100 Hz.
            learn_step_flops: 200_000,
            ..Default::default()
        };
        let mut sogp = invdyn_sogp::Sogp::new(cfg, 18, 6).unwrap();
        sogp.set_prior(Some(gp_prior(&gravity)));
        let schedule = Schedule {
            update_hz: Some(100.0),
            background_hz: None,
            ..Schedule::default()
        };
        let ctl = controller_with(
            Law::Feedforward(Box::new(SogpModel::new(sogp))),
            schedule,
            None,
        );
        let mut plant = invdyn_sim::Plant::new(model.clone(), Default::default()).unwrap();
        let (mut q, mut qd, mut qdd) = ([0.0; 6], [0.0; 6], [0.0; 6]);
        multi_sine(0.0, &mut q, &mut qd, &mut qdd);
        plant.reset(&q, &qd).unwrap();
        Self {
            plant,
            ctl,
            k: 0,
            cpu: CpuTimes(Vec::with_capacity(RUN_TICKS)),
        }
    }

    /// One tick and plant step; the wall time of the tick alone.
    fn tick(&mut self) -> std::time::Duration {
        let (mut q, mut qd, mut qdd) = ([0.0; 6], [0.0; 6], [0.0; 6]);
        multi_sine(self.k as f64 * 1e-3, &mut q, &mut qd, &mut qdd);
        let mut m = [0.0; 18];
        m[..6].copy_from_slice(self.plant.q());
        m[6..12].copy_from_slice(self.plant.qd());
        m[12..].copy_from_slice(self.plant.qdd());
        let mut u = [0.0; 6];
        let t0 = std::time::Instant::now();
        let c0 = thread_cpu_ns();
        self.ctl
            .tick(
                Reference {
                    q: &q,
                    qd: &qd,
                    qdd: &qdd,
                },
                Measured {
                    q: &m[..6],
                    qd: &m[6..12],
                    qdd: &m[12..],
                },
                &mut u,
            )
            .unwrap();
        let dt = t0.elapsed();
        self.cpu.0.push(thread_cpu_ns() - c0);
        self.plant.step(&u).unwrap();
        self.k += 1;
        dt
    }

    /// What the run did; the reason to fail the bench if it did not learn.
    fn summary(&self, index: usize) -> (String, Option<String>) {
        let r = self.ctl.wall_report();
        let c = self.ctl.counters();
        let Law::Feedforward(model) = self.ctl.law() else {
            unreachable!()
        };
        let stats = model
            .as_any()
            .and_then(|a| a.downcast_ref::<SogpModel>())
            .unwrap()
            .sogp()
            .stats();
        let runs: Vec<u64> = stats.outputs.iter().map(|o| o.learning_runs).collect();
        let swaps: Vec<u64> = stats.outputs.iter().map(|o| o.counters.swaps).collect();
        let mut error = 0.0f64;
        let (mut q, mut qd, mut qdd) = ([0.0; 6], [0.0; 6], [0.0; 6]);
        multi_sine(self.k as f64 * 1e-3, &mut q, &mut qd, &mut qdd);
        for (qi, pi) in q.iter().zip(self.plant.q()) {
            error = error.max((qi - pi).abs().to_degrees());
        }
        let line = format!(
            "closed-loop run {index}: {} ticks ({:.1} s simulated), wall p50 {:.1} us, p99 {:.1} us, max {:.1} us, overruns {}; samples enqueued {}, learned {}, dropped {}; background steps {} (deferred {}); optimisations finished per output {runs:?}, swapped in {swaps:?}; final tracking error {error:.2} deg{}",
            r.ticks,
            self.k as f64 * 1e-3,
            r.p50_us,
            r.p99_us,
            r.max_us,
            r.overruns,
            c.samples_enqueued,
            c.samples_learned,
            c.samples_dropped,
            c.background_steps,
            c.background_deferred,
            self.cpu.summary(),
        );
        let mut why = Vec::new();
        if let Some(j) = runs.iter().position(|&n| n == 0) {
            why.push(format!("output {j} finished no optimisation"));
        }
        let not = c.samples_not_learned();
        if not as f64 > MAX_NOT_LEARNED * c.samples_enqueued.max(1) as f64 {
            why.push(format!(
                "{not} of {} samples not learned",
                c.samples_enqueued
            ));
        }
        let fail = (!why.is_empty())
            .then(|| format!("closed-loop run {index}: {} within 5 s", why.join(", ")));
        (line, fail)
    }
}

/// Online hyperparameter learning in a closed 1 kHz loop, 5 s runs (see the module doc).
fn closed_loop(c: &mut Criterion) {
    let model = Model::load("puma560").unwrap();
    let mut g = c.benchmark_group("tick_closed_loop");
    let mut run = Run::new(&model);
    let mut finished = Vec::new();
    g.bench_function("sogp35_hyperparameters_learned_in_5s", |b| {
        b.iter_custom(|iters| {
            let mut total = std::time::Duration::ZERO;
            for _ in 0..iters {
                if run.k == RUN_TICKS {
                    finished.push(run.summary(finished.len()));
                    run = Run::new(&model);
                }
                total += run.tick();
            }
            total
        })
    });
    g.finish();
    let mut failures = Vec::new();
    for (line, fail) in finished {
        eprintln!("{line}");
        failures.extend(fail);
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

criterion_group!(benches, bench, closed_loop);
criterion_main!(benches);
