//! The regressor (2.24) performs no heap allocation once the workspace and the output
//! matrix exist. A counting global allocator counts the allocations of the test's own
//! thread only (the harness's other threads may allocate at any time).

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

use invdyn_dynamics::regressor::{n_parameters, parameters, regressor};
use invdyn_dynamics::{Model, Workspace};
use nalgebra::DMatrix;

struct CountingAlloc;

thread_local! {
    static COUNTING: Cell<bool> = const { Cell::new(false) };
    static COUNT: Cell<usize> = const { Cell::new(0) };
}

fn note() {
    // `try_with`: no panic while thread-local storage is being torn down.
    let on = COUNTING.try_with(|c| c.get()).unwrap_or(false);
    if on {
        let _ = COUNT.try_with(|c| c.set(c.get() + 1));
    }
}

// SAFETY: every call is forwarded unchanged to the system allocator.
unsafe impl GlobalAlloc for CountingAlloc {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        note();
        // SAFETY: same contract as the caller's.
        unsafe { System.alloc(layout) }
    }
    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        note();
        // SAFETY: same contract as the caller's.
        unsafe { System.alloc_zeroed(layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        note();
        // SAFETY: same contract as the caller's.
        unsafe { System.realloc(ptr, layout, new_size) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: same contract as the caller's.
        unsafe { System.dealloc(ptr, layout) }
    }
}

#[global_allocator]
static GLOBAL: CountingAlloc = CountingAlloc;

/// Runs `f` and returns how many allocations this thread made meanwhile.
fn count_allocations(f: impl FnOnce()) -> usize {
    COUNT.with(|c| c.set(0));
    COUNTING.with(|c| c.set(true));
    f();
    COUNTING.with(|c| c.set(false));
    COUNT.with(|c| c.get())
}

#[test]
fn regressor_does_not_allocate() {
    // The counter works (so a zero below means something).
    let sanity = count_allocations(|| drop(std::hint::black_box(vec![1u8; 16])));
    assert!(sanity >= 1, "the counting allocator counts nothing");

    for name in ["puma560", "crs_a460"] {
        let model = Model::load(name).unwrap();
        let n = model.dof();
        let mut ws = Workspace::new(&model);
        let mut y = DMatrix::zeros(n, n_parameters(&model));
        let mut theta = vec![0.0; n_parameters(&model)];
        let q: Vec<f64> = (0..n).map(|i| 0.3 * i as f64 - 0.4).collect();
        let states: Vec<Vec<f64>> = vec![
            (0..n).map(|i| 0.5 - 0.2 * i as f64).collect(),
            vec![0.0; n],
            (0..n).map(|i| -0.1 - 0.3 * i as f64).collect(),
        ];
        let qdd: Vec<f64> = (0..n).map(|i| 1.0 + i as f64).collect();
        // Warm-up (first use of anything lazily initialised).
        regressor(&model, &mut ws, &q, &states[0], &qdd, &mut y).unwrap();

        let mut ok = true;
        let count = count_allocations(|| {
            for qd in &states {
                ok &= regressor(&model, &mut ws, &q, qd, &qdd, &mut y).is_ok();
            }
            ok &= parameters(&model, &mut theta).is_ok();
            // Input errors are plain values too.
            ok &= regressor(&model, &mut ws, &q[..n - 1], &qdd, &qdd, &mut y).is_err();
        });
        assert!(ok, "{name}: unexpected result");
        assert_eq!(count, 0, "{name}: regressor allocated {count} times");
        assert!(y.iter().any(|v| *v != 0.0));
    }
}
