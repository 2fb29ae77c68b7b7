//! The scheduler and the safety net: budgets on the deterministic clock, deferred and
//! dropped work, and learners that misbehave.

use invdyn_controller::*;
use invdyn_dynamics::Model;

/// A learner stand-in: predicts a constant (or NaN), counts updates and background steps.
struct Mock {
    n: usize,
    value: f64,
    updates: usize,
    steps: usize,
    background: bool,
}

impl InverseModel for Mock {
    fn name(&self) -> &'static str {
        "mock"
    }
    fn input_dim(&self) -> usize {
        3 * self.n
    }
    fn output_dim(&self) -> usize {
        self.n
    }
    fn predict(&mut self, _x: &[f64], y: &mut [f64]) -> Result<()> {
        y.fill(self.value);
        Ok(())
    }
    fn learns(&self) -> bool {
        true
    }
    fn update(&mut self, _x: &[f64], _y: &[f64]) -> Result<()> {
        self.updates += 1;
        Ok(())
    }
    fn background_step(&mut self) -> Result<bool> {
        self.steps += 1;
        Ok(true)
    }
    fn has_background_work(&self) -> bool {
        self.background
    }
}

fn config(schedule: Schedule) -> ControllerConfig {
    ControllerConfig {
        period_s: 1e-3,
        gains: Gains {
            kp: vec![100.0; 2],
            kd: vec![10.0; 2],
        },
        fallback_gains: None,
        limits: vec![50.0; 2],
        max_model_output: None,
        schedule,
    }
}

fn run(ctl: &mut Controller, ticks: usize) -> Vec<f64> {
    let (q, qd, qdd) = ([0.1, -0.2], [0.0, 0.5], [1.0, 0.0]);
    let m = ([0.0, 0.0], [0.1, 0.1], [0.0, 0.0]);
    let mut u = vec![0.0; 2];
    let mut all = Vec::new();
    for _ in 0..ticks {
        ctl.tick(
            Reference {
                q: &q,
                qd: &qd,
                qdd: &qdd,
            },
            Measured {
                q: &m.0,
                qd: &m.1,
                qdd: &m.2,
            },
            &mut u,
        )
        .unwrap();
        all.extend_from_slice(&u);
    }
    all
}

fn mock(value: f64, background: bool) -> Box<Mock> {
    Box::new(Mock {
        n: 2,
        value,
        updates: 0,
        steps: 0,
        background,
    })
}

#[test]
fn slow_learner_never_makes_a_tick_late_on_the_cost_clock() {
    // Updates cost 2 ms: more than the whole budget (0.8 ms). Every due update is
    // deferred, none runs, and no tick overruns.
    let costs = Costs {
        control_ns: 30_000,
        update_ns: 2_000_000,
        background_ns: 100_000,
    };
    let schedule = Schedule {
        update_hz: Some(400.0),
        ..Schedule::default()
    };
    let mut ctl = Controller::new(
        config(schedule),
        Law::Feedforward(mock(1.0, false)),
        None,
        Box::new(CostClock::new(costs)),
    )
    .unwrap();
    run(&mut ctl, 1000);
    let c = *ctl.counters();
    assert_eq!(c.samples_learned, 0);
    assert_eq!(c.overruns, 0);
    assert!(c.samples_deferred >= 399, "deferred {}", c.samples_deferred);
    assert!(
        c.samples_dropped > 0,
        "the bounded queue overflowed and dropped samples"
    );
    let r = ctl.report();
    assert!(r.deterministic_clock && r.max_us <= 800.0, "{r:?}");

    // Updates cost 300 us: two fit in a tick after the control law; at 400 Hz the rate
    // is met exactly and nothing is deferred.
    let costs = Costs {
        control_ns: 30_000,
        update_ns: 300_000,
        background_ns: 100_000,
    };
    let schedule = Schedule {
        update_hz: Some(400.0),
        ..Schedule::default()
    };
    let mut ctl = Controller::new(
        config(schedule),
        Law::Feedforward(mock(1.0, false)),
        None,
        Box::new(CostClock::new(costs)),
    )
    .unwrap();
    run(&mut ctl, 1000);
    let c = *ctl.counters();
    assert_eq!(c.samples_learned, 400);
    assert_eq!((c.overruns, c.samples_deferred), (0, 0));
    assert!((ctl.report().updates_per_s - 400.0).abs() < 1e-9);

    // As-budget-allows: 800 us budget - 30 us control = 2 updates of 300 us per tick,
    // but only one new sample arrives per tick.
    let schedule = Schedule {
        update_hz: None,
        ..Schedule::default()
    };
    let mut ctl = Controller::new(
        config(schedule),
        Law::Feedforward(mock(1.0, true)),
        None,
        Box::new(CostClock::new(costs)),
    )
    .unwrap();
    run(&mut ctl, 100);
    let c = *ctl.counters();
    assert_eq!(c.samples_learned, 100);
    // background: 30 + 300 + 100 us fits: one step per tick.
    assert_eq!(c.background_steps, 100);
    assert_eq!(c.overruns, 0);
}

#[test]
fn samples_and_background_steps_are_counted_apart() {
    // Every-tick updates of 300 us fit (30 + 300 < 800 us); a background step of 600 us
    // never does. Every sample is learned, nothing of it deferred or dropped; every due
    // background step is deferred (or, with the drop policy, dropped).
    let costs = Costs {
        control_ns: 30_000,
        update_ns: 300_000,
        background_ns: 600_000,
    };
    for policy in [OverrunPolicy::Defer, OverrunPolicy::Drop] {
        let schedule = Schedule {
            update_hz: Some(1000.0),
            policy,
            ..Schedule::default()
        };
        let mut ctl = Controller::new(
            config(schedule),
            Law::Feedforward(mock(1.0, true)),
            None,
            Box::new(CostClock::new(costs)),
        )
        .unwrap();
        run(&mut ctl, 200);
        let c = *ctl.counters();
        assert_eq!((c.samples_enqueued, c.samples_learned), (200, 200), "{c:?}");
        assert_eq!((c.samples_deferred, c.samples_dropped), (0, 0), "{c:?}");
        assert_eq!(c.samples_not_learned(), 0);
        assert_eq!(c.background_steps, 0);
        let (deferred, dropped) = match policy {
            OverrunPolicy::Defer => (200, 0),
            OverrunPolicy::Drop => (0, 200),
        };
        assert_eq!(
            (c.background_deferred, c.background_dropped),
            (deferred, dropped),
            "{policy:?}: {c:?}"
        );
        let r = ctl.report();
        assert_eq!((r.samples_learned, r.background_deferred), (200, deferred));
        assert!((r.updates_per_s - 1000.0).abs() < 1e-9);
    }
    // Updates of 900 us never fit: at 1 kHz with the drop policy every due sample is
    // dropped (and none deferred); with the defer policy each tick defers one and the
    // bounded queue then drops the oldest. Either way the samples add up.
    for policy in [OverrunPolicy::Defer, OverrunPolicy::Drop] {
        let costs = Costs {
            update_ns: 900_000,
            ..costs
        };
        let schedule = Schedule {
            update_hz: Some(1000.0),
            policy,
            queue_capacity: 8,
            ..Schedule::default()
        };
        let mut ctl = Controller::new(
            config(schedule),
            Law::Feedforward(mock(1.0, false)),
            None,
            Box::new(CostClock::new(costs)),
        )
        .unwrap();
        run(&mut ctl, 100);
        let c = *ctl.counters();
        assert_eq!((c.samples_enqueued, c.samples_learned), (100, 0), "{c:?}");
        match policy {
            OverrunPolicy::Defer => {
                assert_eq!(c.samples_deferred, 100, "{c:?}");
                // 8 wait in the queue, the rest overflowed.
                assert_eq!(c.samples_dropped, 92, "{c:?}");
            }
            OverrunPolicy::Drop => {
                assert_eq!((c.samples_deferred, c.samples_dropped), (0, 100), "{c:?}");
            }
        }
        assert_eq!(c.samples_not_learned(), 100);
    }
}

/// A measured (non-deterministic) clock whose fifth update takes 5 ms (the thread
/// preempted) and every other 50 us; control 10 us.
struct Spiky {
    t: u64,
    updates: u32,
    /// From this update on every update costs 2 ms (`u32::MAX`: never).
    slow_from: u32,
}

impl Clock for Spiky {
    fn now_ns(&mut self) -> u64 {
        self.t
    }
    fn charge(&mut self, op: Operation) {
        self.t += match op {
            Operation::Control => 10_000,
            Operation::Update => {
                self.updates += 1;
                if self.updates == 5 {
                    5_000_000
                } else if self.updates >= self.slow_from {
                    2_000_000
                } else {
                    50_000
                }
            }
            _ => 0,
        };
    }
    fn is_deterministic(&self) -> bool {
        false
    }
}

fn spiky(slow_from: u32) -> Controller {
    let schedule = Schedule {
        update_hz: Some(1000.0),
        ..Schedule::default()
    };
    Controller::new(
        config(schedule),
        Law::Feedforward(mock(1.0, false)),
        None,
        Box::new(Spiky {
            t: 0,
            updates: 0,
            slow_from,
        }),
    )
    .unwrap()
}

#[test]
fn one_slow_update_does_not_stop_learning() {
    // The 5 ms update (a preempted thread, say) raises the running estimate from 50 us
    // to 100 us only: learning goes on at once, nothing waits.
    let mut ctl = spiky(u32::MAX);
    run(&mut ctl, 3000);
    let c = *ctl.counters();
    assert_eq!(c.samples_learned, 3000, "{c:?}");
    assert_eq!(
        (c.samples_deferred, c.samples_not_learned()),
        (0, 0),
        "{c:?}"
    );
}

#[test]
fn a_learner_that_became_slow_is_deferred_within_a_few_updates() {
    // From update 100 on every update costs 2 ms: the estimate doubles per update
    // (100, 200, ..., 1600 us) and passes the 800 us budget after five of them; after
    // that an update runs only when the estimate has decayed below the budget again
    // (from 1.6 ms, ln 2 / 0.01 = 70 ticks), each time doubling it back.
    let mut ctl = spiky(100);
    run(&mut ctl, 3000);
    let c = *ctl.counters();
    let slow_updates = c.samples_learned - 99;
    assert!(
        (5..=5 + 2900 / 60).contains(&slow_updates),
        "{slow_updates} slow updates: {c:?}"
    );
    assert!(c.samples_deferred > 2800, "{c:?}");
}

#[test]
fn the_same_run_is_bit_identical_on_the_cost_clock() {
    let costs = Costs::default();
    let make = || {
        let schedule = Schedule {
            update_hz: Some(400.0),
            background_hz: Some(1.0),
            ..Schedule::default()
        };
        Controller::new(
            config(schedule),
            Law::Feedforward(mock(0.5, true)),
            None,
            Box::new(CostClock::new(costs)),
        )
        .unwrap()
    };
    let (mut a, mut b) = (make(), make());
    assert_eq!(run(&mut a, 500), run(&mut b, 500));
    assert_eq!(a.counters(), b.counters());
    assert_eq!(a.report(), b.report());
}

#[test]
fn a_learner_returning_nan_never_reaches_the_output() {
    let model = Model::load("puma560")
        .unwrap()
        .reduced(2, &[0.0; 4], invdyn_dynamics::edit::ReducedTool::Original)
        .unwrap();
    // With a prior: the prior's prediction is used.
    let prior = Box::new(RbdModel::new(model.gravity_only(), Output::Torque).unwrap());
    let mut ctl = Controller::new(
        config(Schedule::default()),
        Law::Feedforward(mock(f64::NAN, false)),
        Some(prior),
        Box::new(WallClock::default()),
    )
    .unwrap();
    let out = run(&mut ctl, 50);
    assert!(out.iter().all(|v| v.is_finite()));
    assert_eq!(ctl.counters().fallbacks, 50);
    // Absurdly large outputs are treated the same way.
    let mut ctl = Controller::new(
        config(Schedule::default()),
        Law::Feedforward(mock(1e12, false)),
        None,
        Box::new(WallClock::default()),
    )
    .unwrap();
    let out = run(&mut ctl, 10);
    assert!(out.iter().all(|v| v.is_finite() && v.abs() <= 50.0));
    assert_eq!(ctl.counters().fallbacks, 10);
    // Computed-torque form without a prior falls back to feedback only.
    let mut ctl = Controller::new(
        config(Schedule::default()),
        Law::ComputedTorque(mock(f64::INFINITY, false)),
        None,
        Box::new(WallClock::default()),
    )
    .unwrap();
    let out = run(&mut ctl, 10);
    // u = 100 * e + 10 * e' = 100 * [0.1, -0.2] + 10 * [-0.1, 0.4]
    assert!(
        (out[0] - 9.0).abs() < 1e-12 && (out[1] + 16.0).abs() < 1e-12,
        "{:?}",
        &out[..2]
    );
}

#[test]
fn bad_configuration_and_input_are_errors() {
    let bad = |cfg: ControllerConfig, needle: &str| {
        let e = Controller::new(cfg, Law::Pd, None, Box::new(WallClock::default()))
            .unwrap_err()
            .to_string();
        assert!(e.contains(needle), "`{e}` lacks `{needle}`");
    };
    let mut c = config(Schedule::default());
    c.gains.kp = vec![1.0];
    bad(c, "gains.kp");
    let mut c = config(Schedule::default());
    c.limits = vec![1.0, -1.0];
    bad(c, "limits[1]");
    let mut c = config(Schedule::default());
    c.period_s = 0.0;
    bad(c, "period_s");
    bad(
        config(Schedule {
            budget_fraction: 1.5,
            ..Schedule::default()
        }),
        "budget_fraction",
    );
    bad(
        config(Schedule {
            update_hz: Some(-1.0),
            ..Schedule::default()
        }),
        "update_hz",
    );
    // A model of the wrong size.
    let m = Box::new(Mock {
        n: 3,
        value: 0.0,
        updates: 0,
        steps: 0,
        background: false,
    });
    let e = Controller::new(
        config(Schedule::default()),
        Law::Feedforward(m),
        None,
        Box::new(WallClock::default()),
    )
    .unwrap_err();
    assert!(e.to_string().contains("needs 6 -> 2"), "{e}");
    let mut ctl = Controller::new(
        config(Schedule::default()),
        Law::Pd,
        None,
        Box::new(WallClock::default()),
    )
    .unwrap();
    let mut u = [0.0; 2];
    let z = [0.0; 2];
    let nan = [f64::NAN, 0.0];
    assert!(
        ctl.tick(
            Reference {
                q: &nan,
                qd: &z,
                qdd: &z
            },
            Measured {
                q: &z,
                qd: &z,
                qdd: &z
            },
            &mut u
        )
        .is_err()
    );
    assert!(
        ctl.tick(
            Reference {
                q: &z[..1],
                qd: &z,
                qdd: &z
            },
            Measured {
                q: &z,
                qd: &z,
                qdd: &z
            },
            &mut u
        )
        .is_err()
    );
}

/// A learner that refuses every sample, as a hardened learner refuses a poisoning one.
struct Refuser;

impl InverseModel for Refuser {
    fn name(&self) -> &'static str {
        "refuser"
    }
    fn input_dim(&self) -> usize {
        6
    }
    fn output_dim(&self) -> usize {
        2
    }
    fn predict(&mut self, _x: &[f64], y: &mut [f64]) -> Result<()> {
        y.fill(1.0);
        Ok(())
    }
    fn learns(&self) -> bool {
        true
    }
    fn update(&mut self, _x: &[f64], _y: &[f64]) -> Result<()> {
        Err(ControlError::Refused {
            learner: "refuser",
            reason: "non-finite result",
        })
    }
}

#[test]
fn samples_outside_the_envelope_are_counted_not_learned() {
    // `run` measures qd = 0.1 rad/s on both joints.
    let envelope = |qd_max: f64| Envelope {
        q: Some(vec![[-1.0, 1.0]; 2]),
        qd_max: vec![qd_max; 2],
        qdd_max: vec![10.0; 2],
        u_max: None,
    };
    let ctl = |e: Envelope| {
        Controller::new(
            config(Schedule {
                envelope: Some(e),
                ..Schedule::default()
            }),
            Law::Feedforward(mock(1.0, false)),
            None,
            Box::new(WallClock::default()),
        )
        .unwrap()
    };
    let mut outside = ctl(envelope(0.05));
    run(&mut outside, 100);
    let c = *outside.counters();
    assert_eq!((c.samples_learned, c.outside_envelope), (0, 100));
    assert_eq!(outside.report().outside_envelope, 100);
    let mut inside = ctl(envelope(1.0));
    run(&mut inside, 100);
    let c = *inside.counters();
    assert_eq!(c.outside_envelope, 0);
    assert!(c.samples_learned > 0);
    // A command bound below the command in use: outside too.
    let mut low_u = ctl(Envelope {
        u_max: Some(vec![1e-3; 2]),
        ..envelope(1.0)
    });
    run(&mut low_u, 10);
    assert_eq!(low_u.counters().outside_envelope, 10);
    // A position outside the range: q = 0 is outside [0.5, 1].
    let mut far = ctl(Envelope {
        q: Some(vec![[0.5, 1.0]; 2]),
        ..envelope(1.0)
    });
    run(&mut far, 10);
    assert_eq!(far.counters().outside_envelope, 10);
    // Bad envelopes are configuration errors naming the key.
    for (e, needle) in [
        (envelope(0.0), "envelope.qd_max[0]"),
        (envelope(f64::NAN), "envelope.qd_max[0]"),
        (
            Envelope {
                qdd_max: vec![1.0],
                ..envelope(1.0)
            },
            "envelope.qdd_max",
        ),
        (
            Envelope {
                q: Some(vec![[1.0, -1.0]; 2]),
                ..envelope(1.0)
            },
            "envelope.q[0]",
        ),
    ] {
        let err = Controller::new(
            config(Schedule {
                envelope: Some(e),
                ..Schedule::default()
            }),
            Law::Pd,
            None,
            Box::new(WallClock::default()),
        )
        .unwrap_err()
        .to_string();
        assert!(err.contains(needle), "`{err}` lacks `{needle}`");
    }
}

#[test]
fn an_envelope_from_the_model_uses_its_limits() {
    let crs = Model::load("crs_a460").unwrap();
    let e = Envelope::from_model(&crs, 0.1, 5.0, 50.0);
    let q = e.q.as_ref().unwrap();
    for (i, l) in crs.limits().enumerate() {
        let [lo, hi] = l.unwrap();
        assert_eq!(q[i], [lo - 0.1, hi + 0.1]);
        let v = crs.joints()[i].velocity_limit.unwrap_or(5.0);
        assert_eq!(e.qd_max[i], v);
    }
    // The CRS file has speed limits (about pi rad/s), not the default.
    assert!(e.qd_max[0] > 3.0 && e.qd_max[0] < 3.2, "{:?}", e.qd_max);
    assert_eq!(e.qdd_max, vec![50.0; 6]);
}

#[test]
fn refused_samples_are_counted_and_the_loop_goes_on() {
    let mut ctl = Controller::new(
        config(Schedule::default()),
        Law::Feedforward(Box::new(Refuser)),
        None,
        Box::new(WallClock::default()),
    )
    .unwrap();
    run(&mut ctl, 50);
    let c = *ctl.counters();
    assert_eq!(c.ticks, 50);
    // Refused samples are processed, not learned.
    assert_eq!(c.samples_enqueued, 50);
    assert_eq!(c.samples_learned, 0);
    assert_eq!(c.refused, 50);
    assert_eq!(c.samples_not_learned(), 0);
    assert_eq!(ctl.report().refused, 50);
}

#[test]
fn computed_torque_with_an_unusable_model_and_prior_falls_back_to_feedback() {
    // Both the law's model and its prior predict NaN: the command is PD feedback with
    // the fallback gains, not zero.
    let mut ctl = Controller::new(
        config(Schedule {
            learn: false,
            ..Schedule::default()
        }),
        Law::ComputedTorque(mock(f64::NAN, false)),
        Some(mock(f64::NAN, false)),
        Box::new(WallClock::default()),
    )
    .unwrap();
    let u = run(&mut ctl, 1);
    // e = [0.1, -0.2], e' = [-0.1, 0.4]; kp = 100, kd = 10.
    assert_eq!(u, vec![100.0 * 0.1 - 10.0 * 0.1, -100.0 * 0.2 + 10.0 * 0.4]);
    assert_eq!(ctl.counters().fallbacks, 1);
}

/// Records the first input of every sample it learns.
struct Recorder {
    learned: Vec<f64>,
}

impl InverseModel for Recorder {
    fn name(&self) -> &'static str {
        "recorder"
    }
    fn input_dim(&self) -> usize {
        6
    }
    fn output_dim(&self) -> usize {
        2
    }
    fn predict(&mut self, _x: &[f64], y: &mut [f64]) -> Result<()> {
        y.fill(0.0);
        Ok(())
    }
    fn learns(&self) -> bool {
        true
    }
    fn update(&mut self, x: &[f64], _y: &[f64]) -> Result<()> {
        self.learned.push(x[0]);
        Ok(())
    }
    fn as_any(&self) -> Option<&dyn std::any::Any> {
        Some(self)
    }
}

#[test]
fn samples_are_taken_at_the_update_rate_and_each_is_learned_fresh() {
    // 100 Hz at 1 kHz: every tenth tick's sample is taken and learned in its own tick;
    // nothing is queued up, deferred or dropped. The measured q[0] is the tick number.
    for (hz, every) in [(100.0, 10usize), (250.0, 4), (1000.0, 1)] {
        let schedule = Schedule {
            update_hz: Some(hz),
            ..Schedule::default()
        };
        let law = Law::Feedforward(Box::new(Recorder {
            learned: Vec::new(),
        }));
        let mut ctl = Controller::new(
            config(schedule),
            law,
            None,
            Box::new(CostClock::new(Costs::default())),
        )
        .unwrap();
        let mut u = [0.0; 2];
        for k in 0..1000 {
            let q = [k as f64, 0.0];
            ctl.tick(
                Reference {
                    q: &q,
                    qd: &[0.0; 2],
                    qdd: &[0.0; 2],
                },
                Measured {
                    q: &q,
                    qd: &[0.0; 2],
                    qdd: &[0.0; 2],
                },
                &mut u,
            )
            .unwrap();
        }
        let c = *ctl.counters();
        let n = 1000 / every;
        assert_eq!(
            (c.samples_enqueued, c.samples_learned, c.samples_dropped),
            (n as u64, n as u64, 0),
            "{hz} Hz: {c:?}"
        );
        assert_eq!((c.samples_deferred, c.samples_not_learned()), (0, 0));
        let Law::Feedforward(m) = ctl.law() else {
            unreachable!()
        };
        let rec = m.as_any().unwrap().downcast_ref::<Recorder>().unwrap();
        let want: Vec<f64> = (0..n).map(|i| (every - 1 + i * every) as f64).collect();
        assert_eq!(rec.learned, want, "{hz} Hz");
    }
}
