//! Sweep throughput: the wall time of one sweep sample (every controller's run on one
//! sampled plant) with the base's `--quick` durations, for a chapter-4 base (PD, CT on
//! the PUMA 560 figure-8, one settling and one evaluated cycle each) and a chapter-6
//! base (FF and RBD-initialised LWPR on the CRS A460, the quick cycle count), on one
//! thread; then a batch of samples on one worker and on every core, printed as runs
//! per second and per core (the pool's scaling).
//!
//! `cargo bench --bench sweep`

use std::time::Instant;

use criterion::{Criterion, criterion_group, criterion_main};
use invdyn::experiments::pool;
use invdyn::experiments::sweep::SweepPlan;

const CH4: &str = r#"
kind = "sweep"
name = "bench-ch4"
base = "ch4-sim3"
controllers = ["PD", "CT"]
samples = 64
seed = 1
[[axis]]
name = "mass"
target = "plant.masses"
uniform = [-0.2, 0.2]
[[axis]]
name = "payload"
target = "payload.mass"
uniform = [0.0, 1.0]
"#;

const CH6: &str = r#"
kind = "sweep"
name = "bench-ch6"
base = "ch6-payload"
controllers = ["FF", "LWPR RBD"]
samples = 16
seed = 1
[[axis]]
name = "payload"
target = "payload.mass"
uniform = [0.0, 2.0]
"#;

fn plan(text: &str) -> SweepPlan {
    SweepPlan::prepare(text, None, true).expect("bench sweep")
}

fn one_sample(c: &mut Criterion) {
    let mut g = c.benchmark_group("sweep_sample");
    g.sample_size(10);
    for (name, text) in [("ch4_pd_ct_quick", CH4), ("ch6_ff_lwpr_quick", CH6)] {
        let p = plan(text);
        let mut i = 0;
        g.bench_function(name, |b| {
            b.iter(|| {
                let (rows, _) = p
                    .run_samples(&[i % p.samples.len()], 1, &|_, _| {})
                    .expect("sample");
                i += 1;
                assert!(rows.iter().all(|r| r.status == "ok"));
                rows
            })
        });
    }
    g.finish();
}

/// Runs per second on one worker and on every core (printed, not a criterion
/// measurement: the batch is too long to repeat).
fn throughput(_: &mut Criterion) {
    let p = plan(CH4);
    let idx: Vec<usize> = (0..16).collect();
    let runs = (idx.len() * p.sweep.file.controllers.len()) as f64;
    for workers in [1, pool::available()] {
        let t = Instant::now();
        p.run_samples(&idx, workers, &|_, _| {}).expect("batch");
        let s = t.elapsed().as_secs_f64();
        println!(
            "sweep throughput (ch4 quick, {} samples x PD, CT): {workers} worker(s): {:.1} runs/s, {:.1} runs/s per core",
            idx.len(),
            runs / s,
            runs / s / workers as f64
        );
    }
}

criterion_group!(benches, one_sample, throughput);
criterion_main!(benches);
