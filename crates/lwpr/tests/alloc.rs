//! `update`, `query` and every `predict*` method allocate nothing once the model exists,
//! on every path: RF creation (plain, from a template, from a prior, at queries),
//! pruning, added projections, a full pool under both policies, meta learning, the full
//! metric and the bisquare kernel; and the refusals: non-finite and too large samples,
//! updates and queries rolled back after an overflow (with creation, pruning and
//! replacement undone), the outlier gate, non-finite predictions. A counting global allocator counts the allocations of
//! the current thread only, so the harness's other threads cannot disturb the count; one
//! test in this binary (`docs/architecture.md`, "No allocation on hot paths").

mod common;

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

use common::{Rng, cross};
use invdyn_lwpr::{Kernel, Lwpr, LwprConfig, LwprError, MatrixSpec, PoolFullPolicy, Prior};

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

/// A prior with an analytic slope (the closure prior below has none: perturbation).
struct Linear;

impl Prior for Linear {
    fn value(&self, x: &[f64], y: &mut [f64]) {
        for (i, v) in y.iter_mut().enumerate() {
            *v = x.iter().sum::<f64>() * (i + 1) as f64;
        }
    }
    fn slope(&self, _x: &[f64], jac: &mut [f64]) -> bool {
        let n = jac.len() / 2;
        for (k, j) in jac.iter_mut().enumerate() {
            *j = (k / n + 1) as f64;
        }
        true
    }
}

/// `y_d = slope_d x_0` with an analytic slope (allocation-free).
struct Steep([f64; 2]);

impl Prior for Steep {
    fn value(&self, x: &[f64], y: &mut [f64]) {
        y[0] = self.0[0] * x[0];
        y[1] = self.0[1] * x[0];
    }
    fn slope(&self, _x: &[f64], jac: &mut [f64]) -> bool {
        let n = jac.len() / 2;
        for (i, j) in jac.iter_mut().enumerate() {
            *j = if i % n == 0 { self.0[i / n] } else { 0.0 };
        }
        true
    }
}

/// The model with every stored `var_x` of output 1 set to 1e308: the next update of
/// any of its RFs overflows and is rolled back.
fn poisoned(model: &Lwpr) -> Lwpr {
    let mut v: serde_json::Value = serde_json::from_str(&model.to_json().unwrap()).unwrap();
    for x in v["outputs"][1]["fields"]["var_x"].as_array_mut().unwrap() {
        *x = serde_json::json!(1e308);
    }
    Lwpr::from_json(&v.to_string()).unwrap()
}

/// The refusal paths allocate nothing either.
fn refusals_do_not_allocate(tuned: &LwprConfig) {
    let mut rng = Rng::new(23);
    let sample = |rng: &mut Rng| {
        let x = [rng.range(-1.0, 1.0), rng.range(-1.0, 1.0)];
        (x, target(&x))
    };
    let data: Vec<([f64; 2], [f64; 2])> = (0..3000).map(|_| sample(&mut rng)).collect();
    let mut report = Vec::new();

    // non-finite and too large samples, with and without a prior
    let mut model = Lwpr::new(tuned.clone(), 2, 2).unwrap().with_prior(Linear);
    for (x, y) in &data[..500] {
        model.update(x, y).unwrap();
    }
    let before = model.to_json().unwrap();
    let mut y = [0.0; 2];
    let mut refused = 0;
    let count = allocations(|| {
        for (x, t) in &data[500..1000] {
            let bad = [
                model.update(&[f64::NAN, x[1]], t).is_err(),
                model.update(x, &[t[0], f64::INFINITY]).is_err(),
                model.update(x, &[1e200, t[1]]).is_err(),
                model.update(&[x[0], -1e70], t).is_err(),
                model.query(&[1e70, x[1]], &mut y).is_err(),
                model.query(&[x[0], f64::NAN], &mut y).is_err(),
            ];
            refused += bad.iter().filter(|b| **b).count();
        }
    });
    report.push(format!(
        "too large / non-finite: {count} allocations, {refused} refused"
    ));
    assert_eq!((count, refused), (0, 6 * 500), "{}", report.join("\n"));
    assert_eq!(model.to_json().unwrap(), before);
    // a clone is as allocation-free as the original, learning and refusing
    let mut copy = model.clone();
    let count = allocations(|| {
        for (x, t) in &data[1000..1500] {
            copy.update(x, t).unwrap();
            copy.update(x, &[1e200, t[1]]).unwrap_err();
            copy.query(x, &mut y).unwrap();
        }
    });
    report.push(format!("clone: {count} allocations"));
    assert_eq!(count, 0, "{}", report.join("\n"));

    // rollbacks after an overflow in output 1, undoing creation, pruning or
    // replacement in output 0
    let configs = [
        ("creation", tuned.clone()),
        (
            "pruning",
            LwprConfig {
                w_prune: 0.3,
                ..tuned.clone()
            },
        ),
        (
            "replacement",
            LwprConfig {
                max_rfs: 6,
                pool_full: PoolFullPolicy::ReplaceWeakest,
                ..tuned.clone()
            },
        ),
    ];
    for (name, config) in configs {
        let mut healthy = Lwpr::new(config, 2, 2).unwrap();
        for (x, y) in &data[..600] {
            healthy.update(x, &[y[0], 0.0]).unwrap();
        }
        let mut model = poisoned(&healthy);
        let probe = &data[600..1600];
        // which of the probe samples change output 0 structurally on the healthy model
        let mut structural = 0;
        for (x, y) in probe {
            let mut copy = healthy.clone();
            let a = copy.stats().outputs[0].clone();
            copy.update(x, &[y[0], 0.0]).unwrap();
            let b = &copy.stats().outputs[0];
            if b.created > a.created || b.pruned > a.pruned || b.replaced > a.replaced {
                structural += 1;
            }
        }
        let mut accepted = vec![false; probe.len()];
        let mut refused = 0;
        let count = allocations(|| {
            for (i, (x, t)) in probe.iter().enumerate() {
                match model.update(x, &[t[0], 0.0]) {
                    Ok(_) => accepted[i] = true,
                    Err(LwprError::NonFiniteUpdate { output: 1, .. }) => refused += 1,
                    Err(e) => panic!("{e}"),
                }
            }
        });
        report.push(format!(
            "rollback, {name}: {count} allocations, {refused} refused, {structural} structural"
        ));
        assert_eq!(count, 0, "{}", report.join("\n"));
        assert!(refused > 500 && structural > 0, "{}", report.join("\n"));
        // the refused updates left no trace: replaying only the accepted ones gives the
        // same model
        let mut replay = poisoned(&healthy);
        for ((x, t), ok) in probe.iter().zip(&accepted) {
            if *ok {
                replay.update(x, &[t[0], 0.0]).unwrap();
            }
        }
        assert_eq!(replay.to_json().unwrap(), model.to_json().unwrap());
    }

    // a creation (update or query) that would overflow is rolled back
    let steep = LwprConfig {
        init_d: MatrixSpec::Scalar(1e-300),
        ..LwprConfig::default()
    };
    let mut model = Lwpr::new(steep, 2, 2)
        .unwrap()
        .with_prior(Steep([1.0, 1e10]));
    model.update(&[0.5, 0.5], &[0.5, 1.0]).unwrap_err();
    model.query(&[0.5, 0.5], &mut y).unwrap_err();
    let mut refused = 0;
    let count = allocations(|| {
        for (x, t) in &data[..500] {
            refused += model.update(x, t).is_err() as usize;
            refused += model.query(x, &mut y).is_err() as usize;
        }
    });
    report.push(format!(
        "creation overflow: {count} allocations, {refused} refused"
    ));
    assert_eq!((count, refused), (0, 1000), "{}", report.join("\n"));
    assert_eq!(model.total_rfs(), 0);

    // the outlier gate, with 10 % gross outliers after a clean start
    let mut model = Lwpr::new(
        LwprConfig {
            outlier_gate: Some(4.0),
            ..tuned.clone()
        },
        2,
        2,
    )
    .unwrap();
    for (x, y) in &data[..2000] {
        model.update(x, y).unwrap();
    }
    let gated = model.n_outliers();
    let mut sink = 0.0;
    let count = allocations(|| {
        for (i, (x, t)) in data[2000..].iter().enumerate() {
            let t = if i % 10 == 0 { [t[0] + 30.0, t[1]] } else { *t };
            sink += model.update(x, &t).unwrap()[0];
        }
    });
    std::hint::black_box(sink);
    let refused = model.n_outliers() - gated;
    report.push(format!(
        "outlier gate: {count} allocations, {refused} refused"
    ));
    assert_eq!(count, 0, "{}", report.join("\n"));
    assert!(refused >= 90, "{}", report.join("\n"));

    // a prediction that would be NaN (the prior) is an error
    let model = Lwpr::new(tuned.clone(), 2, 2)
        .unwrap()
        .with_prior(|x: &[f64], y: &mut [f64]| {
            y[0] = x[0];
            y[1] = if x[0] > 0.0 { f64::NAN } else { x[1] };
        });
    let (mut conf, mut w, mut jac) = ([0.0; 2], [0.0; 2], [0.0; 4]);
    let mut refused = 0;
    let count = allocations(|| {
        for (x, _) in &data[..500] {
            refused += model.predict(x, &mut y).is_err() as usize;
            refused += model
                .predict_with_confidence(x, &mut y, &mut conf, &mut w)
                .is_err() as usize;
            refused += model.predict_jacobian(x, &mut y, &mut jac).is_err() as usize;
        }
    });
    report.push(format!(
        "non-finite predictions: {count} allocations, {refused} refused"
    ));
    assert_eq!(count, 0, "{}", report.join("\n"));
    assert!(refused > 600, "{}", report.join("\n"));
    eprintln!("{}", report.join("\n"));
}

/// Counters summed over the outputs.
fn total(s: &invdyn_lwpr::LwprStats) -> invdyn_lwpr::OutputStats {
    let mut t = invdyn_lwpr::OutputStats::default();
    for o in &s.outputs {
        t.created += o.created;
        t.pruned += o.pruned;
        t.refused += o.refused;
        t.replaced += o.replaced;
        t.projections_added += o.projections_added;
        t.projections_refused += o.projections_refused;
        t.created_from_prior += o.created_from_prior;
        t.created_at_query += o.created_at_query;
    }
    t
}

fn target(x: &[f64]) -> [f64; 2] {
    let c = cross(x[0], x[1]);
    let rest: f64 = x[2..].iter().map(|v| v.sin()).sum();
    [c + 0.2 * rest, (x[0] - x[x.len() - 1]).powi(2) + 0.3 * rest]
}

#[test]
fn update_query_and_predict_do_not_allocate() {
    let tuned = LwprConfig {
        init_d: MatrixSpec::Scalar(50.0),
        init_alpha: MatrixSpec::Scalar(250.0),
        w_gen: 0.2,
        ..LwprConfig::default()
    };
    let low_d = LwprConfig {
        init_d: MatrixSpec::Scalar(1.0),
        ..LwprConfig::default()
    };
    // (name, configuration, inputs, samples, also run with priors)
    let configs: Vec<(&str, LwprConfig, usize, usize, bool)> = vec![
        ("defaults", LwprConfig::default(), 2, 3000, true),
        (
            "pruning",
            LwprConfig {
                w_prune: 0.4,
                ..tuned.clone()
            },
            2,
            3000,
            true,
        ),
        ("projections", low_d.clone(), 4, 4000, false),
        (
            "full pool, skip",
            LwprConfig {
                max_rfs: 8,
                ..tuned.clone()
            },
            2,
            3000,
            true,
        ),
        (
            "full pool, replace",
            LwprConfig {
                max_rfs: 8,
                pool_full: PoolFullPolicy::ReplaceWeakest,
                ..tuned.clone()
            },
            2,
            3000,
            true,
        ),
        (
            "meta + full metric",
            LwprConfig {
                meta: true,
                diag_only: false,
                ..tuned.clone()
            },
            3,
            1500,
            true,
        ),
        (
            "bisquare",
            LwprConfig {
                kernel: Kernel::Bisquare,
                ..tuned.clone()
            },
            2,
            3000,
            true,
        ),
        (
            "capped projections",
            LwprConfig {
                max_projections: Some(2),
                ..low_d
            },
            4,
            4000,
            false,
        ),
    ];
    let mut report = Vec::new();
    for prior in 0..3 {
        for (name, config, n_in, n_samples, with_priors) in &configs {
            if prior > 0 && !with_priors {
                continue;
            }
            let started = std::time::Instant::now();
            let mut model = Lwpr::new(config.clone(), *n_in, 2).unwrap();
            match prior {
                1 => model.set_prior(Linear),
                2 => model.set_prior(|x: &[f64], y: &mut [f64]| {
                    y[0] = x[0].sin();
                    y[1] = x[1] * x[0];
                }),
                _ => {}
            }
            let mut rng = Rng::new(17);
            let data: Vec<(Vec<f64>, [f64; 2])> = (0..*n_samples)
                .map(|_| {
                    let x: Vec<f64> = (0..*n_in).map(|_| rng.range(-1.0, 1.0)).collect();
                    let y = target(&x);
                    (x, y)
                })
                .collect();
            let queries: Vec<Vec<f64>> = (0..200)
                .map(|i| {
                    (0..*n_in)
                        .map(|_| rng.range(-1.5, 1.5) + (i % 7) as f64)
                        .collect()
                })
                .collect();
            // warm up on part of the data, then count on the rest
            for (x, y) in &data[..300] {
                model.update(x, y).unwrap();
            }
            let stats_before = model.stats();
            let mut y = [0.0; 2];
            let (mut conf, mut w) = ([0.0; 2], [0.0; 2]);
            let mut jac = vec![0.0; 2 * n_in];
            let mut sink = 0.0;
            let count = allocations(|| {
                for (x, t) in &data[300..] {
                    sink += model.update(x, t).unwrap()[0];
                    model.predict(x, &mut y).unwrap();
                    model
                        .predict_with_confidence(x, &mut y, &mut conf, &mut w)
                        .unwrap();
                    model.predict_jacobian(x, &mut y, &mut jac).unwrap();
                    sink += y[0] + conf[1] + w[0] + jac[1];
                }
                for q in &queries {
                    model.predict(q, &mut y).unwrap();
                    model.predict_jacobian(q, &mut y, &mut jac).unwrap();
                    model.query(q, &mut y).unwrap();
                    sink += y[1];
                }
            });
            std::hint::black_box(sink);
            let after = model.stats();
            let (b, a) = (total(&stats_before), total(&after));
            report.push(format!(
                "prior {prior} {name} ({:.2} s): {count} allocations; created {} pruned {} refused {} replaced {} projections {} from prior {}",
                started.elapsed().as_secs_f64(),
                a.created - b.created,
                a.pruned - b.pruned,
                a.refused - b.refused,
                a.replaced - b.replaced,
                a.projections_added - b.projections_added,
                a.created_from_prior - b.created_from_prior,
            ));
            assert_eq!(count, 0, "{}", report.last().unwrap());
            // the intended paths were exercised while counting
            assert!(a.created > b.created || a.refused > b.refused, "{name}");
            let r = report.last().unwrap();
            match *name {
                "pruning" => assert!(a.pruned > b.pruned, "{r}"),
                "projections" => assert!(a.projections_added > b.projections_added, "{r}"),
                "full pool, skip" => assert!(a.refused > b.refused, "{r}"),
                "full pool, replace" => assert!(a.replaced > b.replaced, "{r}"),
                "capped projections" => {
                    assert!(a.projections_refused > b.projections_refused, "{r}")
                }
                _ => {}
            }
            if prior > 0 && !name.starts_with("full pool") {
                assert!(a.created_from_prior > b.created_from_prior, "{r}");
                assert!(a.created_at_query > b.created_at_query, "{r}");
            }
        }
    }
    eprintln!("{}", report.join("\n"));
    refusals_do_not_allocate(&tuned);
}
