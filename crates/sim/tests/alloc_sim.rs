//! The per-tick paths of the simulator allocate nothing: plant steps (RK4 and Euler,
//! torque and voltage input), sensor sampling (quantised, noisy, filtered), trajectory
//! lookup and the MCAP message encoding. One test per binary; only the current thread's
//! allocations are counted.

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

use invdyn_dynamics::Model;
use invdyn_sim::trajectory::PersistentExcitation;
use invdyn_sim::*;

struct Counting;
thread_local! {
    static COUNT: Cell<usize> = const { Cell::new(0) };
}
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        let _ = COUNT.try_with(|c| c.set(c.get() + 1));
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        let _ = COUNT.try_with(|c| c.set(c.get() + 1));
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}
#[global_allocator]
static GLOBAL: Counting = Counting;

fn count<F: FnMut()>(mut f: F) -> usize {
    f();
    let before = COUNT.with(|c| c.get());
    f();
    COUNT.with(|c| c.get()) - before
}

#[test]
fn ticks_do_not_allocate() {
    let probe = count(|| {
        std::hint::black_box(vec![1u8; 3]);
    });
    assert_eq!(probe, 1, "the counter counts");
    let mut results = Vec::new();
    for (robot, actuation) in [
        ("puma560", Actuation::Torque),
        ("crs_a460", Actuation::Voltage),
    ] {
        for integrator in [Integrator::Rk4, Integrator::SemiImplicitEuler] {
            let model = Model::load(robot).unwrap();
            let cfg = PlantConfig {
                actuation,
                integrator,
                substeps: 2,
                ..PlantConfig::default()
            };
            let mut plant = Plant::new(model, cfg).unwrap();
            plant.reset(&[0.1; 6], &[0.2; 6]).unwrap();
            let cmd = [1.0; 6];
            results.push((
                format!("{robot} {integrator:?} step"),
                count(|| plant.step(&cmd).unwrap()),
            ));
        }
    }
    let crs = Model::load("crs_a460").unwrap();
    let cfg = SensorConfig {
        ideal: false,
        quantize: true,
        noise_std: 1e-4,
        cutoff_hz: Some(20.0),
        seed: 1,
        ..Default::default()
    };
    let mut sensors = Sensors::new(&crs, 1e-3, cfg).unwrap();
    let mut m = Measurement::zeros(6);
    results.push((
        "sensors.measure".into(),
        count(|| {
            sensors
                .measure(&[0.1; 6], &[0.0; 6], &[0.0; 6], &mut m)
                .unwrap()
        }),
    ));
    let pe = PersistentExcitation {
        a: vec![0.0; 6],
        b: vec![0.1; 6],
        w: 1.0,
        form: Default::default(),
    };
    let traj = pe.tabulate(1e-3, 1.0).unwrap();
    let mut k = 0;
    results.push((
        "trajectory.sample".into(),
        count(|| {
            k += 1;
            std::hint::black_box(traj.sample(k));
        }),
    ));
    let mut buf = Vec::with_capacity(1024);
    let names = vec!["q".to_string(), "qd".to_string()];
    results.push((
        "log::encode".into(),
        count(|| {
            buf.clear();
            invdyn_sim::log::encode(&mut buf, 0.123, &names, &[&[0.1; 6], &[f64::NAN; 6]]);
        }),
    ));
    for (what, n) in results {
        assert_eq!(n, 0, "{what} allocated {n} times");
    }
}
