//! SPGP's batch fit against GPy's FITC on 21-input robot data (the oracle is a peer
//! implementation of the same model, run beside this crate, not vendored).
//!
//! The data: inverse dynamics of a 7-link planar arm along motor babbling with noise
//! (`tests/common/arm7.rs`): 800 training and 200 test rows, 21 inputs `[q, qd, qdd]`;
//! learned are all 7 torques, each output on its own (one `Spgp` with 7 outputs, output
//! `j` seeded `j`). GPy 1.16 fitted FITC (RBF ARD kernel, random subset of the training
//! inputs as initial pseudo-inputs, its default L-BFGS-B, 1000 evaluations) on the same
//! rows, normalised as `config` normalises them here (inputs and outputs divided by the
//! training columns' population standard deviations, no centring); its test nMSE per
//! output and how it was made are stored in `tests/data/gpy_fitc_reference.json`. The
//! ignored test `dump_parity_data` writes the CSV files GPy read.
//!
//! The claim: `Spgp::fit` with the same `M` and the default configuration (500 NCG
//! iterations, `fit_max_iterations`) reaches a mean test nMSE over the outputs within
//! 1.1x of GPy's (nMSE = MSE over the population variance of the test column). The
//! mean, not each output: FITC's likelihood has many optima, and two optimisers differ
//! by tens of percent in test nMSE on one output, in both directions.
//!
//! Measured at M = 35 (release, shared 2-core machine, about 15 s): ours 0.0052 /
//! 0.0069 / 0.0065 / 0.0106 / 0.0072 / 0.0127 / 0.0169 (torques 0..6, mean 0.0094)
//! against GPy's 0.0326 / 0.0085 / 0.0039 / 0.0096 / 0.0078 / 0.0142 / 0.0163 (mean
//! 0.0133), at a better FITC likelihood on every torque. At M = 200 (ignored: about 6
//! minutes) ours has a mean of 0.00116 against GPy's 0.00114 (1.02x).

#[path = "common/arm7.rs"]
mod arm7;
mod common;

use std::time::Instant;

use arm7::{N_IN, babbling, column_std};
use invdyn_sogp::{GpConfig, Spgp};
use nalgebra::DMatrix;
use serde_json::Value;

const SEED: u64 = 21;
const SEGMENTS: usize = 5;
const PER_SEGMENT: usize = 200;
/// The tolerance on the mean nMSE.
const RATIO: f64 = 1.1;

struct Data {
    train: Vec<Vec<f64>>,
    test: Vec<Vec<f64>>,
}

fn data() -> Data {
    let (train, test) = babbling(SEED, SEGMENTS, PER_SEGMENT);
    Data { train, test }
}

fn matrices(rows: &[Vec<f64>], targets: &[usize]) -> (DMatrix<f64>, DMatrix<f64>) {
    let x = DMatrix::from_fn(rows.len(), N_IN, |i, d| rows[i][d]);
    let y = DMatrix::from_fn(rows.len(), targets.len(), |i, j| rows[i][N_IN + targets[j]]);
    (x, y)
}

/// The defaults, `M` pseudo-inputs, standard-deviation normalisation.
fn config(d: &Data, m: usize, targets: &[usize]) -> GpConfig {
    let sd = column_std(&d.train);
    GpConfig {
        capacity: Some(m),
        norm_in: Some(sd[..N_IN].to_vec()),
        norm_out: Some(targets.iter().map(|&t| sd[N_IN + t]).collect()),
        ..GpConfig::default()
    }
}

/// Test nMSE per target and the fit's seconds.
fn run(d: &Data, cfg: GpConfig, targets: &[usize]) -> (Vec<f64>, f64) {
    let (x, y) = matrices(&d.train, targets);
    let mut gp = Spgp::new(cfg, N_IN, targets.len()).unwrap();
    let t = Instant::now();
    let rep = gp.fit(&x, &y).unwrap();
    let secs = t.elapsed().as_secs_f64();
    for (j, r) in rep.optimisations.iter().enumerate() {
        let r = r.as_ref().expect("the fit optimises");
        println!(
            "target {}: FITC nlml {:.1} -> {:.1}, {} iterations, {} evaluations, {:?}, \
             noise {:.2e}",
            targets[j],
            r.initial_nlml,
            r.final_nlml,
            r.iterations,
            r.evaluations,
            r.status,
            gp.stats().outputs[j].hyperparameters.noise_variance()
        );
        assert!(r.final_nlml < r.initial_nlml);
    }
    let sd = column_std(&d.test);
    let mut sq = vec![0.0; targets.len()];
    let mut mu = vec![0.0; targets.len()];
    for row in &d.test {
        gp.predict_mean(&row[..N_IN], &mut mu).unwrap();
        for (j, &t) in targets.iter().enumerate() {
            sq[j] += (mu[j] - row[N_IN + t]).powi(2);
        }
    }
    let nmse = (0..targets.len())
        .map(|j| sq[j] / d.test.len() as f64 / sd[N_IN + targets[j]].powi(2))
        .collect();
    (nmse, secs)
}

/// GPy's `(targets, nMSE)` at `M` from the reference file.
fn reference(m: usize) -> (Vec<usize>, Vec<f64>) {
    let text = include_str!("data/gpy_fitc_reference.json");
    let doc: Value = serde_json::from_str(text).unwrap();
    let outputs = doc["runs"][m.to_string()]["outputs"]
        .as_array()
        .unwrap_or_else(|| panic!("no reference for M = {m}"));
    outputs
        .iter()
        .map(|o| {
            (
                o["target"].as_u64().unwrap() as usize,
                o["nmse"].as_f64().unwrap(),
            )
        })
        .unzip()
}

fn mean(v: &[f64]) -> f64 {
    v.iter().sum::<f64>() / v.len() as f64
}

fn parity(m: usize) {
    let d = data();
    let (targets, theirs) = reference(m);
    let (ours, secs) = run(&d, config(&d, m, &targets), &targets);
    println!(
        "M = {m}: targets {targets:?}, nMSE {ours:?} (mean {:.5}) in {secs:.1} s; \
         GPy {theirs:?} (mean {:.5})",
        mean(&ours),
        mean(&theirs)
    );
    assert!(
        mean(&ours) <= RATIO * mean(&theirs),
        "M = {m}: mean nMSE {} is more than {RATIO} x GPy's {}",
        mean(&ours),
        mean(&theirs)
    );
}

#[test]
fn fit_with_35_pseudo_inputs_is_within_1_1x_of_gpy() {
    parity(35);
}

#[test]
#[ignore = "slow: about 6 minutes in release (mean nMSE 0.00116 vs GPy's 0.00114)"]
fn fit_with_200_pseudo_inputs_is_within_1_1x_of_gpy() {
    parity(200);
}

/// Writes `train.csv` and `test.csv` (21 inputs `x1..x21`, then the 7 torques
/// `y1..y7`) into the folder named by `SPGP_GPY_DUMP`.
#[test]
#[ignore = "writes the data for a run of GPy"]
fn dump_parity_data() {
    let dir = std::path::PathBuf::from(
        std::env::var("SPGP_GPY_DUMP").expect("set SPGP_GPY_DUMP to a folder"),
    );
    let d = data();
    let header: Vec<String> = (1..=N_IN)
        .map(|i| format!("x{i}"))
        .chain((1..=arm7::JOINTS).map(|i| format!("y{i}")))
        .collect();
    for (name, rows) in [("train.csv", &d.train), ("test.csv", &d.test)] {
        let mut s = header.join(",") + "\n";
        for r in rows.iter() {
            let v: Vec<String> = r.iter().map(|v| format!("{v:?}")).collect();
            s += &(v.join(",") + "\n");
        }
        std::fs::write(dir.join(name), s).unwrap();
    }
}
