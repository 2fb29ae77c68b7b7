//! The regressor (2.24) performs no heap allocation once the workspace and the output
//! matrix exist. A counting global allocator counts the allocations of the test's own
//! thread only (the harness's other threads may allocate at any time).

use invdyn_dynamics::regressor::{n_parameters, parameters, regressor};
use invdyn_dynamics::{Model, Workspace};
use nalgebra::DMatrix;

#[path = "common/counting_alloc.rs"]
mod counting_alloc;

#[global_allocator]
static GLOBAL: counting_alloc::CountingAlloc = counting_alloc::CountingAlloc;

/// Runs `f` and returns how many allocations this thread made meanwhile.
fn count_allocations(f: impl FnOnce()) -> usize {
    counting_alloc::allocations(f).0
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
