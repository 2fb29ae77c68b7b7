//! The "cross" benchmark of Vijayakumar, D'Souza and Schaal (2005): 2-D inputs uniform on
//! [-1, 1]^2, targets with Gaussian noise of sd 0.1, test on the noise-free 41 x 41 grid,
//! nMSE = MSE / var(test targets), median over 5 seeds. Thresholds from issue 4; the
//! reference library reaches 0.086 (defaults, 5k), 0.033 (tuned, 5k), 0.021 (tuned, 20k).

mod common;

use common::{cross_run, cross_tuned, median};
use invdyn_lwpr::LwprConfig;

fn median_nmse(config: LwprConfig, n: usize) -> f64 {
    let runs: Vec<f64> = (0..5)
        .map(|seed| cross_run(config.clone(), n, seed).0)
        .collect();
    eprintln!("n = {n}: nMSE per seed {runs:?}");
    median(runs)
}

#[test]
fn cross_defaults_5k() {
    let e = median_nmse(LwprConfig::default(), 5_000);
    assert!(e <= 0.095, "median nMSE {e}");
}

#[test]
fn cross_tuned_5k() {
    let e = median_nmse(cross_tuned(), 5_000);
    assert!(e <= 0.036, "median nMSE {e}");
}

#[test]
fn cross_tuned_20k() {
    let e = median_nmse(cross_tuned(), 20_000);
    assert!(e <= 0.023, "median nMSE {e}");
}
