//! Proves that the hot paths allocate nothing after construction: SOGP `update`,
//! `predict`, `predict_mean` and online learning steps (including the hyperparameter
//! swap and posterior rebuild), SPGP `update`, `predict` and incremental re-optimisation
//! steps, exact GP `update` and `predict`; and that refusing allocates nothing either:
//! non-finite and too large samples, updates that would overflow, the outlier gate, an
//! exhausted exact GP and predictions that would not be finite. A counting global
//! allocator counts the allocations of the current thread only; one test per binary.

mod common;

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::sync::Arc;

use common::{Rng, f2, targets, uniform_points};
use invdyn_sogp::{
    ExactGp, GpConfig, GpError, Gpr, Hyperparameters, KernelKind, LearnStatus, SharedPrior, Sogp,
    Spgp,
};
use serde_json::Value;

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

fn allocations<F: FnMut()>(mut f: F) -> usize {
    let before = COUNT.with(|c| c.get());
    f();
    COUNT.with(|c| c.get()) - before
}

#[test]
fn hot_paths_do_not_allocate() {
    let mut checks: Vec<(&str, usize)> = Vec::new();
    let prior: SharedPrior = Arc::new(|x: &[f64], m: &mut [f64]| {
        m[0] = x[0];
        m[1] = -x[1];
    });
    let cfg = GpConfig {
        capacity: Some(10),
        window: Some(20),
        lengthscales: Some(vec![1.0, 1.0]),
        signal_variance: Some(1.0),
        noise_variance: Some(0.1),
        rebuild_every: 7,
        max_iterations: 3,
        ..GpConfig::default()
    };
    let mut rng = Rng::new(1);
    let mut pts: Vec<[f64; 2]> = (0..4000)
        .map(|_| [rng.uniform(-2.0, 2.0), rng.uniform(-2.0, 2.0)])
        .collect();
    pts.push([0.0, 0.0]);

    // SOGP: warm up past capacity so that every update is an add plus a delete.
    let mut sogp = Sogp::new(cfg.clone(), 2, 2)
        .unwrap()
        .with_prior(prior.clone());
    for p in &pts[..50] {
        sogp.update(p, &[f2(p), 1.0]).unwrap();
    }
    let (mut m, mut v) = ([0.0; 2], [0.0; 2]);
    let mut i = 50;
    checks.push((
        "sogp update",
        allocations(|| {
            for _ in 0..500 {
                let p = pts[i];
                i += 1;
                sogp.update(&p, &[f2(&p), 1.0]).unwrap();
            }
        }),
    ));
    checks.push((
        "sogp update_with_prior",
        allocations(|| {
            sogp.update_with_prior(&[0.1, 0.2], &[1.0, 2.0], &[0.5, 0.5])
                .unwrap();
        }),
    ));
    checks.push((
        "sogp predict",
        allocations(|| {
            for p in &pts[..100] {
                sogp.predict(p, &mut m, &mut v).unwrap();
            }
        }),
    ));
    checks.push((
        "sogp predict_mean",
        allocations(|| {
            for p in &pts[..100] {
                sogp.predict_mean(p, &mut m).unwrap();
            }
        }),
    ));
    checks.push((
        "sogp rejected input",
        allocations(|| {
            assert!(sogp.update(&[f64::NAN, 0.0], &[0.0, 0.0]).is_err());
        }),
    ));
    let mut swapped = 0;
    checks.push((
        "sogp learn_step (runs, swaps, rebuilds)",
        allocations(|| {
            for _ in 0..200 {
                let p = pts[i];
                i += 1;
                sogp.update(&p, &[f2(&p), 1.0]).unwrap();
                if let Some((_, LearnStatus::Swapped)) = sogp.learn_step() {
                    swapped += 1;
                }
            }
        }),
    ));
    assert!(
        swapped >= 2,
        "the learning steps swapped hyperparameters in {swapped} times"
    );
    // The same with a trust region (`hyper_trust`): clamping the points is in place.
    let mut held = Sogp::new(
        GpConfig {
            hyper_trust: Some(0.5),
            ..cfg.clone()
        },
        2,
        2,
    )
    .unwrap();
    for p in &pts[..50] {
        held.update(p, &[f2(p), 1.0]).unwrap();
    }
    let mut held_swaps = 0;
    checks.push((
        "sogp learn_step with a trust region",
        allocations(|| {
            for p in &pts[50..250] {
                held.update(p, &[f2(p), 1.0]).unwrap();
                if let Some((_, LearnStatus::Swapped)) = held.learn_step() {
                    held_swaps += 1;
                }
            }
        }),
    ));
    assert!(held_swaps >= 1, "with a trust region: {held_swaps} swaps");

    // Exact GP: update up to its capacity, predict.
    let mut rng = Rng::new(2);
    let x = uniform_points(&mut rng, 40, 2, -2.0, 2.0);
    let y1 = targets(&mut rng, &x, 0.1, f2);
    let y = nalgebra::DMatrix::from_fn(40, 2, |r, c| y1[r] * (c as f64 + 1.0));
    let mut gpr = Gpr::new(
        GpConfig {
            capacity: Some(80),
            optimise: false,
            ..cfg.clone()
        },
        2,
        2,
    )
    .unwrap();
    gpr.fit(&x, &y).unwrap();
    let mut gpr = Gpr::from_json(&gpr.to_json().unwrap()).unwrap();
    let _ = gpr.update(&[0.3, 0.3], &[0.0, 0.0]);
    checks.push((
        "gpr update",
        allocations(|| {
            for p in &pts[..30] {
                gpr.update(p, &[f2(p), 0.0]).unwrap();
            }
        }),
    ));
    checks.push((
        "gpr predict",
        allocations(|| {
            for p in &pts[..30] {
                gpr.predict(p, &mut m, &mut v).unwrap();
            }
        }),
    ));

    // SPGP: batch fit (allocates), then incremental updates, predictions and learning.
    let mut spgp = Spgp::new(
        GpConfig {
            capacity: Some(8),
            window: Some(60),
            max_iterations: 3,
            ..cfg.clone()
        },
        2,
        2,
    )
    .unwrap()
    .with_prior(prior.clone());
    spgp.fit(&x, &y).unwrap();
    let mut spgp = Spgp::from_json(&spgp.to_json().unwrap())
        .unwrap()
        .with_prior(prior);
    spgp.update(&pts[0], &[0.0, 0.0]).unwrap();
    spgp.predict(&pts[0], &mut m, &mut v).unwrap();
    checks.push((
        "spgp update",
        allocations(|| {
            for p in &pts[..200] {
                spgp.update(p, &[f2(p), 1.0]).unwrap();
            }
        }),
    ));
    checks.push((
        "spgp predict",
        allocations(|| {
            for p in &pts[..100] {
                spgp.predict(p, &mut m, &mut v).unwrap();
                spgp.predict_mean(p, &mut m).unwrap();
            }
        }),
    ));
    let mut spgp_swaps = 0;
    checks.push((
        "spgp learn_step (runs, swaps, rebuilds)",
        allocations(|| {
            for p in &pts[200..400] {
                spgp.update(p, &[f2(p), 1.0]).unwrap();
                if let Some((_, LearnStatus::Swapped)) = spgp.learn_step() {
                    spgp_swaps += 1;
                }
            }
        }),
    ));
    assert!(spgp_swaps >= 1, "SPGP learning swapped {spgp_swaps} times");

    // Refusals. SOGP: too large values (also after the prior), an update that would
    // overflow (a valid saved model with a coefficient near MAX_STATE), the outlier gate,
    // a prediction that would not be finite.
    checks.push((
        "sogp refused: too large",
        allocations(|| {
            let r = sogp.update(&[0.0, 0.0], &[1e200, 1e200]);
            assert!(matches!(r, Err(GpError::TooLarge { .. })), "{r:?}");
            let r = sogp.update(&[1e61, 0.0], &[0.0, 0.0]);
            assert!(matches!(r, Err(GpError::TooLarge { .. })), "{r:?}");
            let r = sogp.update_with_prior(&[0.0, 0.0], &[1e308, 0.0], &[-1e308, 0.0]);
            assert!(matches!(r, Err(GpError::TooLarge { .. })), "{r:?}");
        }),
    ));
    let mut doc: Value = serde_json::from_str(&sogp.to_json().unwrap()).unwrap();
    doc["outputs"][1]["alpha"][0] = Value::from(9.9e199);
    let mut near = Sogp::from_json(&doc.to_string()).unwrap();
    let bv = near.output(1).basis_vectors()[..2].to_vec();
    checks.push((
        "sogp refused: would overflow",
        allocations(|| {
            let r = near.update(&bv, &[0.0, 0.0]);
            assert!(
                matches!(r, Err(GpError::NonFiniteUpdate { output: 1, .. })),
                "{r:?}"
            );
        }),
    ));
    // A correction of ~1e300 (coefficient 9e199, norm_out 1e100) on a prior of f64::MAX.
    let scaled = GpConfig {
        norm_out: Some(vec![1e100]),
        optimise: false,
        ..cfg.clone()
    };
    let mut big = Sogp::new(scaled, 2, 1).unwrap();
    big.update(&[0.0, 0.0], &[1e60]).unwrap();
    let mut doc: Value = serde_json::from_str(&big.to_json().unwrap()).unwrap();
    doc["outputs"][0]["alpha"][0] = Value::from(9e199);
    let big = Sogp::from_json(&doc.to_string())
        .unwrap()
        .with_prior(Arc::new(|_: &[f64], m: &mut [f64]| m[0] = f64::MAX));
    let (mut m1, mut v1) = ([0.0], [0.0]);
    checks.push((
        "sogp predict: not finite",
        allocations(|| {
            let r = big.predict(&[0.0, 0.0], &mut m1, &mut v1);
            assert!(matches!(r, Err(GpError::NonFiniteResult { .. })), "{r:?}");
        }),
    ));
    let gated_cfg = GpConfig {
        outlier_gate: Some(4.0),
        ..cfg.clone()
    };
    let mut gated = Sogp::new(gated_cfg.clone(), 2, 2).unwrap();
    for p in &pts[..60] {
        gated.update(p, &[f2(p), 1.0]).unwrap();
    }
    checks.push((
        "sogp refused: outlier",
        allocations(|| {
            let r = gated.update(&[0.1, 0.1], &[f2(&[0.1, 0.1]) + 100.0, 1.0]);
            assert!(
                matches!(r, Err(GpError::Outlier { output: 0, .. })),
                "{r:?}"
            );
        }),
    ));
    assert_eq!(gated.stats().outliers, 1);

    // SPGP: too large, outlier.
    let mut gated_spgp = Spgp::new(gated_cfg.clone(), 2, 2).unwrap();
    gated_spgp.fit(&x, &y).unwrap();
    let _ = gated_spgp.update(&pts[1], &[f2(&pts[1]), 2.0]);
    checks.push((
        "spgp refused: too large, not finite, outlier",
        allocations(|| {
            let r = spgp.update(&[0.0, 0.0], &[0.0, -1e61]);
            assert!(matches!(r, Err(GpError::TooLarge { .. })), "{r:?}");
            let r = spgp.update(&[0.0, f64::NAN], &[0.0, 0.0]);
            assert!(matches!(r, Err(GpError::NonFinite { .. })), "{r:?}");
            let r = gated_spgp.update(&[0.1, 0.1], &[f2(&[0.1, 0.1]) + 100.0, 2.0]);
            assert!(matches!(r, Err(GpError::Outlier { .. })), "{r:?}");
        }),
    ));

    // Exact GP: too large, outlier, exhausted; the building block's overflow refusal.
    let mut gated_gpr = Gpr::new(
        GpConfig {
            capacity: Some(50),
            optimise: false,
            ..gated_cfg
        },
        2,
        2,
    )
    .unwrap();
    gated_gpr.fit(&x, &y).unwrap();
    let _ = gated_gpr.update(&[0.2, 0.2], &[0.0, 0.0]);
    while gpr.update(&pts[7], &[0.0, 0.0]).is_ok() {}
    let hp = Hyperparameters::new(KernelKind::SeArd, 1, &[1.0], 1.0, 1e-6, 0.0).unwrap();
    let mut exact = ExactGp::new(hp, 4);
    exact.add(&[0.0], 1.0).unwrap();
    checks.push((
        "gpr refused: too large, outlier, exhausted, would overflow",
        allocations(|| {
            let r = gpr.update(&[1e300, 0.0], &[0.0, 0.0]);
            assert!(matches!(r, Err(GpError::TooLarge { .. })), "{r:?}");
            let r = gpr.update(&[0.0, 0.0], &[0.0, 0.0]);
            assert!(matches!(r, Err(GpError::CapacityExhausted { .. })), "{r:?}");
            let r = gated_gpr.update(&[0.1, 0.1], &[f2(&[0.1, 0.1]) + 100.0, 2.0]);
            assert!(matches!(r, Err(GpError::Outlier { .. })), "{r:?}");
            let r = exact.add(&[0.01], 1e300);
            assert!(matches!(r, Err(GpError::NonFiniteUpdate { .. })), "{r:?}");
        }),
    ));

    let bad: Vec<_> = checks.iter().filter(|(_, n)| *n > 0).collect();
    assert!(bad.is_empty(), "allocations in hot paths: {bad:?}");
}
