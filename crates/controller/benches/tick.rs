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
//!
//! `tick_worst_case/*` measures the worst tick of the learning benches apart from the
//! machine: on a shared VM the CPU time of the same work varies several-fold from one
//! run to the next, so the maximum of one pass is the machine's. Each learning
//! controller runs on the deterministic cost clock, so that every replay of the same
//! 20000 states does the same work tick by tick; the bench prints the largest over
//! ticks of each tick's smallest CPU time over the replays, beside the single-pass
//! maximum, and `calibration_fixed_workload` shows what the same method and the
//! single pass give for a fixed arithmetic workload.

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
    controller_on(law, schedule, fallback, Box::new(WallClock::default()))
}

fn controller_on(
    law: Law,
    schedule: Schedule,
    fallback: Option<Box<dyn InverseModel>>,
    clock: Box<dyn Clock>,
) -> Controller {
    let cfg = ControllerConfig {
        period_s: 1e-3,
        gains: Gains::from_natural_frequency(6, 20.0, 1.0),
        fallback_gains: None,
        limits: vec![300.0; 6],
        max_model_output: None,
        schedule,
    };
    Controller::new(cfg, law, fallback, clock).unwrap()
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
    let states = learning_states();
    let mut g = c.benchmark_group("tick_learning");
    let runs = learning_setups(&model);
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

criterion_group!(benches, bench, closed_loop, worst_case);
criterion_main!(benches);

/// The moving (PE-like) states the learning benches feed, 4 s at 1 kHz: measured =
/// reference, `[q, qd, qdd]`.
fn learning_states() -> Vec<[f64; 18]> {
    (0..4000)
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
        .collect()
}

type Prior = Option<Box<dyn InverseModel>>;

/// The learning benches, fresh: name, law, schedule and fallback model. LWPR with the
/// RBD prior (also with the confidence blend), SOGP (35 basis vectors, gravity prior)
/// with hyperparameter steps as the budget allows; every tick's sample is due at once
/// (1 kHz updates).
fn learning_setups(model: &Model) -> Vec<(&'static str, Law, Schedule, Prior)> {
    let rbd = || Box::new(RbdModel::new(model.clone(), Output::Torque).unwrap());
    let prior = RbdPrior::new(model.clone(), Output::Torque).unwrap();
    let gprior = RbdPrior::new(model.gravity_only(), Output::Torque).unwrap();
    let lwpr = || {
        let mut l = invdyn_lwpr::Lwpr::new(invdyn_lwpr::LwprConfig::default(), 18, 6).unwrap();
        l.set_shared_prior(lwpr_prior(&prior));
        l
    };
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
    vec![
        (
            "lwpr_rbd_prior_update_every_tick",
            Law::Feedforward(Box::new(LwprModel::new(lwpr()))),
            every_tick.clone(),
            None,
        ),
        (
            "lwpr_rbd_prior_update_every_tick_blended",
            Law::Feedforward(Box::new(LwprModel::new(lwpr()))),
            blended,
            Some(rbd()),
        ),
        (
            "sogp35_gravity_prior_update_every_tick_plus_ncg",
            Law::Feedforward(Box::new(SogpModel::new(sogp))),
            every_tick,
            None,
        ),
    ]
}

/// Ticks of one replay of the worst-case bench.
const REPLAY_TICKS: usize = 20_000;

/// One tick of a learning controller on state `s` (measured = reference).
fn learning_tick(ctl: &mut Controller, s: &[f64; 18], u: &mut [f64; 6]) {
    let r = Reference {
        q: &s[..6],
        qd: &s[6..12],
        qdd: &s[12..],
    };
    let m = Measured {
        q: &s[..6],
        qd: &s[6..12],
        qdd: &s[12..],
    };
    ctl.tick(r, m, std::hint::black_box(u)).unwrap();
}

/// The work of the learning ticks apart from the machine's jitter. On a shared VM the
/// CPU time of one tick varies several-fold for the same work (the calibration below:
/// a fixed arithmetic workload), so the maximum of one pass measures the machine. Here
/// each learning controller runs on the deterministic cost clock, which makes its
/// schedule, and so every tick's work, the same in every replay of the same
/// `REPLAY_TICKS` states; the replays are repeated for criterion's measurement time,
/// and the printed worst case is the largest over ticks of each tick's smallest CPU
/// time over the replays (the tick's work with the least interference), beside the
/// single-pass maximum. The cost clock charges the default `Costs` (20 us control,
/// 50 us per update and background step) against the 800 us budget, so every tick
/// learns its sample and takes a hyperparameter step: at least the work the wall-clock
/// benches do.
fn worst_case(c: &mut Criterion) {
    let model = Model::load("puma560").unwrap();
    let states = learning_states();
    let mut g = c.benchmark_group("tick_worst_case");
    let n_setups = learning_setups(&model).len();
    for index in 0..=n_setups {
        let name = if index < n_setups {
            learning_setups(&model)[index].0
        } else {
            "calibration_fixed_workload"
        };
        let fresh = || {
            let (_, law, schedule, fallback) = learning_setups(&model).swap_remove(index);
            controller_on(
                law,
                schedule,
                fallback,
                Box::new(CostClock::new(Costs::default())),
            )
        };
        // times[r][k]: CPU time of tick k in replay r (ns).
        let mut times: Vec<Vec<u64>> = Vec::new();
        let mut current: Vec<u64> = Vec::with_capacity(REPLAY_TICKS);
        let mut ctl = (index < n_setups).then(fresh);
        // What the last whole replay learned.
        let mut learned = String::new();
        let mut u = [0.0; 6];
        let mut work = [1.0f64; 256];
        g.bench_function(name, |b| {
            b.iter_custom(|iters| {
                let mut total = std::time::Duration::ZERO;
                for _ in 0..iters {
                    let k = current.len();
                    let t0 = std::time::Instant::now();
                    let c0 = thread_cpu_ns();
                    match ctl.as_mut() {
                        Some(ctl) => learning_tick(ctl, &states[k % states.len()], &mut u),
                        None => fixed_workload(&mut work),
                    }
                    current.push(thread_cpu_ns() - c0);
                    total += t0.elapsed();
                    if current.len() == REPLAY_TICKS {
                        times.push(std::mem::replace(
                            &mut current,
                            Vec::with_capacity(REPLAY_TICKS),
                        ));
                        if let Some(done) = ctl.is_some().then(|| ctl.replace(fresh())).flatten() {
                            let c = done.counters();
                            learned = format!(
                                "; a replay learned {} of {} samples ({} deferred, {} dropped), {} hyperparameter steps, {} overruns",
                                c.samples_learned,
                                c.samples_enqueued,
                                c.samples_deferred,
                                c.samples_dropped,
                                c.background_steps,
                                c.overruns,
                            );
                        }
                    }
                }
                total
            })
        });
        if times.is_empty() {
            // Left out by a criterion filter, or too short a measurement for a replay.
            continue;
        }
        let mut min = times[0].clone();
        for t in &times[1..] {
            for (m, &v) in min.iter_mut().zip(t) {
                *m = (*m).min(v);
            }
        }
        let (at, worst) = min
            .iter()
            .enumerate()
            .max_by_key(|&(_, v)| *v)
            .map(|(k, &v)| (k, v))
            .unwrap();
        let single = times.iter().flatten().max().copied().unwrap_or(0);
        eprintln!(
            "{name}: worst case over {} replays of {REPLAY_TICKS} ticks (largest per-tick minimum CPU time) {:.1} us at tick {at}{}; single-pass max {:.1} us{learned}",
            times.len(),
            worst as f64 * 1e-3,
            CpuTimes(min).summary(),
            single as f64 * 1e-3,
        );
    }
    g.finish();
}

/// A fixed arithmetic workload of about 40 us: what the machine's jitter does to the
/// same work every time.
fn fixed_workload(a: &mut [f64; 256]) {
    for k in 0..40_000 {
        let i = k % a.len();
        a[i] = a[i] * 0.999_999 + 1e-9 * k as f64;
    }
    std::hint::black_box(a);
}
