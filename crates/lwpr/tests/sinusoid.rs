//! The 1-D noisy decaying sinusoid of thesis Fig. 3.1 (the reference library's 1-D
//! demonstration): y = 5 + 10 sin(7.8 ln(1 + x)) / (1 + 0.1 x^2) + 0.1 x N(0, 1) on
//! x in [0, 10], 500 samples for 20 shuffled epochs, init_D = 20, init_alpha = 40,
//! penalty 1e-4. Stated result: nMSE on the noise-free function (500 points) <= 0.025,
//! median over 5 seeds (measured about 0.011 with about 20 RFs).

mod common;

use common::{Rng, median, nmse};
use invdyn_lwpr::{Lwpr, LwprConfig, MatrixSpec};

fn f(x: f64) -> f64 {
    5.0 + 10.0 * (7.8 * (1.0 + x).ln()).sin() / (1.0 + 0.1 * x * x)
}

fn run(seed: u64) -> (f64, usize) {
    let config = LwprConfig {
        init_d: MatrixSpec::Scalar(20.0),
        init_alpha: MatrixSpec::Scalar(40.0),
        penalty: 1e-4,
        ..LwprConfig::default()
    };
    let mut model = Lwpr::new(config, 1, 1).unwrap();
    let mut rng = Rng::new(seed);
    let xs: Vec<f64> = (0..500).map(|_| 10.0 * rng.uniform()).collect();
    let ys: Vec<f64> = xs.iter().map(|&x| f(x) + 0.1 * x * rng.normal()).collect();
    let mut order: Vec<usize> = (0..xs.len()).collect();
    for _ in 0..20 {
        for i in (1..order.len()).rev() {
            let j = (rng.next_u64() % (i as u64 + 1)) as usize;
            order.swap(i, j);
        }
        for &i in &order {
            model.update(&[xs[i]], &[ys[i]]).unwrap();
        }
    }
    let mut pred = Vec::new();
    let mut truth = Vec::new();
    let mut y = [0.0];
    for k in 0..500 {
        let x = 10.0 * k as f64 / 499.0;
        model.predict(&[x], &mut y).unwrap();
        pred.push(y[0]);
        truth.push(f(x));
    }
    (nmse(&pred, &truth), model.total_rfs())
}

#[test]
fn decaying_sinusoid_is_learned() {
    let runs: Vec<(f64, usize)> = (0..5).map(run).collect();
    eprintln!("nMSE and RFs per seed: {runs:?}");
    let e = median(runs.iter().map(|r| r.0).collect());
    assert!(e <= 0.025, "median nMSE {e}");
    assert!(runs.iter().all(|r| r.1 >= 5 && r.1 <= 60));
}
