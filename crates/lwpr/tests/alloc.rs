//! `update`, `query` and every `predict*` method allocate nothing once the model exists,
//! on every path: RF creation (plain, from a template, from a prior, at queries),
//! pruning, added projections, a full pool under both policies, meta learning, the full
//! metric and the bisquare kernel. A counting global allocator counts the allocations of
//! the current thread only, so the harness's other threads cannot disturb the count; one
//! test in this binary (`docs/architecture.md`, "No allocation on hot paths").

mod common;

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

use common::{Rng, cross};
use invdyn_lwpr::{Kernel, Lwpr, LwprConfig, MatrixSpec, PoolFullPolicy, Prior};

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
}
