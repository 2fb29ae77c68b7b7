//! Criterion benches, group "latency vs dataset size" (thesis Figure 5.8): SOGP update and
//! prediction (M = 35 and M = 200), SPGP prediction (M = 35) and exact GPR prediction
//! after N = 2k, 4k, ..., 14k training points on 18-D and 21-D inputs.
//!
//! Run with
//! `cargo bench -p invdyn-sogp --bench latency`
//! (one benchmark: append e.g. `-- 'sogp35/update/21d/14000'`).
//!
//! Inputs are a synthetic arm trajectory (q, qd, qdd of 6 or 7 joints, sums of
//! sinusoids) and the target a smooth torque-like function of them, as in the
//! `online_learning` test. Models use hyperparameters chosen from the data
//! (`optimise = false`: learning is not what is measured). Benchmark ids are
//! `<model>/<operation>/<D>d/<N>`; operations are `update` (one sample, mutating the
//! model), `predict_mean` (mean only) and `predict` (mean and variance).
//!
//! An exact GP on N points needs an N x N Cholesky factor (14k points: 1.6 GB and
//! minutes of setup), so by default GPR is measured up to 4000 points; set
//! `INVDYN_BENCH_GPR_MAX=14000` to go further. Without `--bench` (as `cargo test
//! --all-targets` runs it) every benchmark runs once on N = 500.

use std::hint::black_box;
use std::time::Duration;

use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};
use invdyn_sogp::{GpConfig, Gpr, Sogp, Spgp};
use nalgebra::DMatrix;

#[path = "common/arm_data.rs"]
mod arm_data;
use arm_data::data;

fn row(x: &DMatrix<f64>, i: usize) -> Vec<f64> {
    (0..x.ncols()).map(|d| x[(i, d)]).collect()
}

fn config(capacity: usize) -> GpConfig {
    GpConfig {
        capacity: Some(capacity),
        optimise: false,
        ..GpConfig::default()
    }
}

fn latency(c: &mut Criterion) {
    let bench_mode = std::env::args().any(|a| a == "--bench");
    let sizes: Vec<usize> = if bench_mode {
        (1..=7).map(|k| 2000 * k).collect()
    } else {
        vec![500]
    };
    let gpr_max: usize = std::env::var("INVDYN_BENCH_GPR_MAX")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(4000);
    let mut group = c.benchmark_group("latency vs dataset size");
    group
        .warm_up_time(Duration::from_millis(300))
        .measurement_time(Duration::from_secs(1))
        .sample_size(20);
    for joints in [6usize, 7] {
        let d = 3 * joints;
        let (xq, _) = data(joints, 256, 99);
        let queries: Vec<Vec<f64>> = (0..xq.nrows()).map(|i| row(&xq, i)).collect();
        for &n in &sizes {
            let (x, y) = data(joints, n, 7 + joints as u64);
            let (xu, yu) = data(joints, 4096, 1234);
            let updates: Vec<(Vec<f64>, f64)> =
                (0..xu.nrows()).map(|i| (row(&xu, i), yu[(i, 0)])).collect();
            for m in [35usize, 200] {
                let mut sogp = Sogp::new(config(m), d, 1).expect("sogp");
                sogp.fit(&x, &y).expect("sogp fit");
                let name = format!("sogp{m}");
                let mut k = 0;
                group.bench_with_input(
                    BenchmarkId::new(format!("{name}/update/{d}d"), n),
                    &n,
                    |b, _| {
                        b.iter(|| {
                            let (xi, yi) = &updates[k % updates.len()];
                            k += 1;
                            sogp.update(black_box(xi), &[*yi]).expect("update")
                        })
                    },
                );
                let mut mean = [0.0];
                let mut var = [0.0];
                let mut q = 0;
                group.bench_with_input(
                    BenchmarkId::new(format!("{name}/predict_mean/{d}d"), n),
                    &n,
                    |b, _| {
                        b.iter(|| {
                            q += 1;
                            sogp.predict_mean(black_box(&queries[q % queries.len()]), &mut mean)
                                .expect("predict")
                        })
                    },
                );
                group.bench_with_input(
                    BenchmarkId::new(format!("{name}/predict/{d}d"), n),
                    &n,
                    |b, _| {
                        b.iter(|| {
                            q += 1;
                            sogp.predict(
                                black_box(&queries[q % queries.len()]),
                                &mut mean,
                                &mut var,
                            )
                            .expect("predict")
                        })
                    },
                );
            }
            let mut spgp = Spgp::new(config(35), d, 1).expect("spgp");
            spgp.fit(&x, &y).expect("spgp fit");
            let (mut mean, mut var, mut q) = ([0.0], [0.0], 0);
            group.bench_with_input(
                BenchmarkId::new(format!("spgp35/predict_mean/{d}d"), n),
                &n,
                |b, _| {
                    b.iter(|| {
                        q += 1;
                        spgp.predict_mean(black_box(&queries[q % queries.len()]), &mut mean)
                            .expect("predict")
                    })
                },
            );
            group.bench_with_input(
                BenchmarkId::new(format!("spgp35/predict/{d}d"), n),
                &n,
                |b, _| {
                    b.iter(|| {
                        q += 1;
                        spgp.predict(black_box(&queries[q % queries.len()]), &mut mean, &mut var)
                            .expect("predict")
                    })
                },
            );
            if n <= gpr_max {
                let mut gpr = Gpr::new(config(n), d, 1).expect("gpr");
                gpr.fit(&x, &y).expect("gpr fit");
                group.bench_with_input(
                    BenchmarkId::new(format!("gpr/predict_mean/{d}d"), n),
                    &n,
                    |b, _| {
                        b.iter(|| {
                            q += 1;
                            gpr.predict_mean(black_box(&queries[q % queries.len()]), &mut mean)
                                .expect("predict")
                        })
                    },
                );
                group.bench_with_input(
                    BenchmarkId::new(format!("gpr/predict/{d}d"), n),
                    &n,
                    |b, _| {
                        b.iter(|| {
                            q += 1;
                            gpr.predict(black_box(&queries[q % queries.len()]), &mut mean, &mut var)
                                .expect("predict")
                        })
                    },
                );
            }
        }
    }
    group.finish();
}

criterion_group!(benches, latency);
criterion_main!(benches);
