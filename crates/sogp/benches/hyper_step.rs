//! Criterion benches, group "hyperparameter step vs basis size": the cost of online
//! hyperparameter learning as the number of basis vectors / pseudo-inputs `M` grows
//! (`M` = 10, 20, 35, 50, 100) on 18-D arm data (the PUMA's `[q, qd, qdd]`).
//!
//! - `evaluation/<M>`: one whole objective and gradient evaluation (VFE, the SOGP's
//!   default `learn_objective`) on `M` inducing inputs and `M + 100` points (the BVs
//!   plus the default window), as [`SparseWorkspace::nlml`] computes it.
//! - `sogp_learn_step/<M>`: one [`Sogp::learn_step`] of a SOGP with the default window
//!   (100) after 3,000 samples, optimising all the time (one bounded work unit of an
//!   evaluation, or the validation or swap at the end of an optimisation).
//! - `spgp_learn_step/<M>`: one [`Spgp::learn_step`] of an incremental SPGP with its
//!   default buffer (2,000 samples), after 3,000 samples.
//!
//! Run with `cargo bench -p invdyn-sogp --bench hyper_step`. Without `--bench` (as
//! `cargo test --all-targets` runs it) every benchmark runs once.

use std::hint::black_box;
use std::time::Duration;

use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};
// The one internal this bench needs (see `invdyn_sogp::bench_support`).
use invdyn_sogp::bench_support::{SparseObjective, SparseWorkspace};
use invdyn_sogp::{GpConfig, Hyperparameters, KernelKind, Sogp, Spgp};

#[path = "common/arm_data.rs"]
mod arm_data;
use arm_data::data;

const JOINTS: usize = 6;
const WINDOW: usize = 100;

fn learning(capacity: usize) -> GpConfig {
    GpConfig {
        capacity: Some(capacity),
        optimise: true,
        ..GpConfig::default()
    }
}

fn hyper_step(c: &mut Criterion) {
    let d = 3 * JOINTS;
    let mut group = c.benchmark_group("hyperparameter step vs basis size");
    group
        .warm_up_time(Duration::from_millis(300))
        .measurement_time(Duration::from_secs(1))
        .sample_size(20);
    let (x, y) = data(JOINTS, 3000, 11);
    let rows: Vec<Vec<f64>> = (0..x.nrows())
        .map(|i| (0..d).map(|k| x[(i, k)]).collect())
        .collect();
    for m in [10usize, 20, 35, 50, 100] {
        // One evaluation: the first M points are the inducing inputs.
        let n = m + WINDOW;
        let xs: Vec<f64> = rows[..n].iter().flatten().copied().collect();
        let ys: Vec<f64> = (0..n).map(|i| y[(i, 0)]).collect();
        let hp = Hyperparameters::new(KernelKind::SeArd, d, &[1.5], 1.0, 0.1, 0.0)
            .expect("hyperparameters");
        let mut ws = SparseWorkspace::new(n, m, d);
        let mut grad = vec![0.0; hp.n_params()];
        group.bench_with_input(BenchmarkId::new("evaluation", m), &m, |b, _| {
            b.iter(|| {
                ws.nlml(
                    SparseObjective::Vfe,
                    &hp,
                    &xs[..m * d],
                    m,
                    black_box(&xs),
                    &ys,
                    n,
                    1e-6,
                    Some(&mut grad),
                    None,
                )
                .expect("nlml")
            })
        });
        let mut sogp = Sogp::new(learning(m), d, 1).expect("sogp");
        let mut spgp = Spgp::new(learning(m), d, 1).expect("spgp");
        for (i, r) in rows.iter().enumerate() {
            sogp.update(r, &[y[(i, 0)]]).expect("sogp update");
            spgp.update(r, &[y[(i, 0)]]).expect("spgp update");
        }
        group.bench_with_input(BenchmarkId::new("sogp_learn_step", m), &m, |b, _| {
            b.iter(|| black_box(sogp.learn_step()))
        });
        group.bench_with_input(BenchmarkId::new("spgp_learn_step", m), &m, |b, _| {
            b.iter(|| black_box(spgp.learn_step()))
        });
    }
    group.finish();
}

criterion_group!(benches, hyper_step);
criterion_main!(benches);
