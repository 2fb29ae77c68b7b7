//! A complete controller tick allocates nothing: PD, feedforward and computed torque with
//! the rigid-body model, adaptive computed torque with its parameter update, and learned
//! control with LWPR and SOGP updating (and SOGP learning hyperparameters), also with
//! the confidence blend on (LWPR with and without its prior, SOGP). One test per
//! binary; only the current thread is counted.

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

use invdyn_controller::*;
use invdyn_dynamics::Model;

struct Counting;
thread_local! {
    static ON: Cell<bool> = const { Cell::new(false) };
    static COUNT: Cell<usize> = const { Cell::new(0) };
}
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        if ON.try_with(|c| c.get()).unwrap_or(false) {
            let _ = COUNT.try_with(|c| c.set(c.get() + 1));
        }
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        if ON.try_with(|c| c.get()).unwrap_or(false) {
            let _ = COUNT.try_with(|c| c.set(c.get() + 1));
        }
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}
#[global_allocator]
static GLOBAL: Counting = Counting;

fn count(f: impl FnOnce()) -> usize {
    COUNT.with(|c| c.set(0));
    ON.with(|c| c.set(true));
    f();
    ON.with(|c| c.set(false));
    COUNT.with(|c| c.get())
}

#[test]
fn ticks_do_not_allocate() {
    assert_eq!(
        count(|| drop(std::hint::black_box(vec![1u8]))),
        1,
        "the counter counts"
    );
    let model = Model::load("puma560").unwrap();
    let rbd = || Box::new(RbdModel::new(model.clone(), Output::Torque).unwrap());
    let prior = RbdPrior::new(model.clone(), Output::Torque).unwrap();
    let lwpr = |with_prior: bool| {
        let mut l = invdyn_lwpr::Lwpr::new(invdyn_lwpr::LwprConfig::default(), 18, 6).unwrap();
        if with_prior {
            l.set_shared_prior(lwpr_prior(&prior));
        }
        Box::new(LwprModel::new(l))
    };
    let sogp = || {
        let mut s = invdyn_sogp::Sogp::new(
            invdyn_sogp::GpConfig {
                capacity: Some(35),
                ..Default::default()
            },
            18,
            6,
        )
        .unwrap();
        s.set_prior(Some(gp_prior(&prior)));
        Box::new(SogpModel::new(s))
    };
    let laws: Vec<(&str, Law)> = vec![
        ("lwpr feedforward, learning", Law::Feedforward(lwpr(true))),
        (
            "sogp computed torque, learning + NCG",
            Law::ComputedTorque(sogp()),
        ),
        (
            "lwpr feedforward, learning, blended",
            Law::Feedforward(lwpr(true)),
        ),
        (
            "lwpr without prior computed torque, learning, blended",
            Law::ComputedTorque(lwpr(false)),
        ),
        (
            "sogp feedforward, learning + NCG, blended",
            Law::Feedforward(sogp()),
        ),
        ("pd", Law::Pd),
        ("feedforward", Law::Feedforward(rbd())),
        ("computed torque", Law::ComputedTorque(rbd())),
        (
            "adaptive",
            Law::Adaptive(Box::new(
                Adaptive::new(
                    model.with_inertial_scale(1.1).unwrap(),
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
        let cfg = ControllerConfig {
            period_s: 1e-3,
            gains: Gains::from_natural_frequency(6, 20.0, 1.0),
            fallback_gains: None,
            limits: vec![300.0; 6],
            max_model_output: None,
            // The envelope check runs on every enqueued sample.
            schedule: Schedule {
                envelope: Some(Envelope::from_model(&model, 0.1, 10.0, 100.0)),
                blend: name.contains("blended").then(|| Blend {
                    scale: vec![1.0; 6],
                }),
                ..Schedule::default()
            },
        };
        let mut ctl =
            Controller::new(cfg, law, Some(rbd()), Box::new(WallClock::default())).unwrap();
        let q = [0.1, 0.7, -1.9, 0.2, 0.4, -0.3];
        let qd = [0.2; 6];
        let qdd = [0.5; 6];
        let mq = [0.11, 0.69, -1.91, 0.2, 0.41, -0.3];
        let mut u = [0.0; 6];
        // A slowly moving measured state, so that learners keep seeing new samples.
        let states: Vec<[f64; 6]> = (0..40)
            .map(|k| std::array::from_fn(|i| mq[i] + 1e-3 * k as f64))
            .collect();
        let mut run = |s: &[f64; 6], u: &mut [f64; 6]| {
            ctl.tick(
                Reference {
                    q: &q,
                    qd: &qd,
                    qdd: &qdd,
                },
                Measured {
                    q: s,
                    qd: &qd,
                    qdd: &qdd,
                },
                u,
            )
            .unwrap()
        };
        for s in &states[..20] {
            run(s, &mut u);
        }
        let n = count(|| {
            for s in &states[20..] {
                run(s, &mut u);
            }
        });
        assert_eq!(n, 0, "{name}: a tick allocated {n} times");
        assert_eq!(ctl.counters().ticks, 40, "{name}");
        let c = *ctl.counters();
        if name.contains("learning") {
            assert!(c.samples_learned >= 20, "{name}: {c:?}");
        }
        if name.contains("blended") {
            assert_eq!(c.blended_ticks, 40, "{name}: {c:?}");
            let w = c.mean_blend_weight().unwrap();
            assert!((0.0..=1.0).contains(&w), "{name}: {w}");
        } else {
            assert_eq!(c.blended_ticks, 0, "{name}");
        }
    }
}
