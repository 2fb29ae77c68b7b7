//! Latency versus dataset size (thesis Fig. 5.8): the time of one `update` and one
//! `predict` after 2k, 4k, ..., 14k training points on an 18-D input (a 6-DOF arm's q,
//! qd, qdd) and a 21-D input (7 DOF), with the receptive-field count in every figure's
//! name. Run with `cargo bench -p invdyn-lwpr --bench latency`.
//!
//! The reference library costs about 0.15-0.4 us per RF for an update or a prediction
//! on 21-D inputs; the figure to compare is the time divided by the RF count.

mod common;

use std::hint::black_box;
use std::time::Duration;

use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};
use invdyn_lwpr::{Lwpr, LwprConfig, MatrixSpec, NormSpec};

/// Parameters for trajectory data: inputs normalised by their standard deviation, RFs
/// of unit width there, a slower metric learning rate than the default.
fn config(norm_in: Vec<f64>) -> LwprConfig {
    LwprConfig {
        init_d: MatrixSpec::Scalar(1.0),
        init_alpha: MatrixSpec::Scalar(10.0),
        norm_in: NormSpec::List(norm_in),
        ..LwprConfig::default()
    }
}

fn latency(c: &mut Criterion) {
    let mut group = c.benchmark_group("latency vs dataset size");
    for dof in [6usize, 7] {
        let d = 3 * dof;
        let data = common::trajectory(dof, 16_000);
        let mut model = Lwpr::new(config(common::input_std(&data[..14_000])), d, dof).unwrap();
        let mut trained = 0;
        for size in (2_000..=14_000).step_by(2_000) {
            for (x, y) in &data[trained..size] {
                model.update(x, y).unwrap();
            }
            trained = size;
            let rfs = model.total_rfs();
            let probe = &data[size..size + 1_000];
            eprintln!(
                "{d}-D after {size} points: {rfs} RFs ({:?} per output)",
                model.rfs_per_output()
            );
            let label = format!("{size} pts, {rfs} RFs");
            let mut y = vec![0.0; dof];
            let mut i = 0;
            group.bench_function(BenchmarkId::new(format!("predict {d}-D"), &label), |b| {
                b.iter(|| {
                    let (x, _) = &probe[i % probe.len()];
                    i += 1;
                    model.predict(black_box(x), &mut y).unwrap();
                    black_box(y[0])
                })
            });
            let mut copy = model.clone();
            let mut i = 0;
            group.bench_function(BenchmarkId::new(format!("update {d}-D"), &label), |b| {
                b.iter(|| {
                    let (x, t) = &probe[i % probe.len()];
                    i += 1;
                    black_box(copy.update(black_box(x), t).unwrap()[0])
                })
            });
        }
    }
    group.finish();
}

criterion_group! {
    name = benches;
    config = Criterion::default()
        .warm_up_time(Duration::from_millis(500))
        .measurement_time(Duration::from_secs(2))
        .sample_size(20);
    targets = latency
}
criterion_main!(benches);
