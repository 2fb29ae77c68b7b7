//! Shared helpers of the integration tests: a small deterministic PRNG (no dependency),
//! the "cross" function of the LWPR paper and the normalised mean squared error.
#![allow(dead_code)]

use invdyn_lwpr::{Lwpr, LwprConfig, MatrixSpec};

/// SplitMix64: deterministic, seedable, good enough for test data.
pub struct Rng(u64);

impl Rng {
    pub fn new(seed: u64) -> Rng {
        Rng(seed
            .wrapping_mul(0x9E37_79B9_7F4A_7C15)
            .wrapping_add(0x1234_5678))
    }

    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Uniform on [0, 1).
    pub fn uniform(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }

    /// Uniform on [lo, hi).
    pub fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.uniform()
    }

    /// Standard normal (Box-Muller).
    pub fn normal(&mut self) -> f64 {
        let u1 = self.uniform().max(1e-300);
        let u2 = self.uniform();
        (-2.0 * u1.ln()).sqrt() * (2.0 * std::f64::consts::PI * u2).cos()
    }
}

/// The "cross" function of Vijayakumar, D'Souza and Schaal (2005).
pub fn cross(x1: f64, x2: f64) -> f64 {
    let a = (-10.0 * x1 * x1).exp();
    let b = (-50.0 * x2 * x2).exp();
    let c = 1.25 * (-5.0 * (x1 * x1 + x2 * x2)).exp();
    a.max(b).max(c)
}

/// The noise-free 41 x 41 test grid on [-1, 1]^2 with its targets.
pub fn cross_grid() -> Vec<([f64; 2], f64)> {
    let mut v = Vec::with_capacity(41 * 41);
    for i in 0..41 {
        for j in 0..41 {
            let x = [-1.0 + 0.05 * i as f64, -1.0 + 0.05 * j as f64];
            v.push((x, cross(x[0], x[1])));
        }
    }
    v
}

/// MSE / population variance of the targets.
pub fn nmse(pred: &[f64], truth: &[f64]) -> f64 {
    let n = truth.len() as f64;
    let mean = truth.iter().sum::<f64>() / n;
    let var = truth.iter().map(|t| (t - mean).powi(2)).sum::<f64>() / n;
    let mse = pred
        .iter()
        .zip(truth)
        .map(|(p, t)| (p - t).powi(2))
        .sum::<f64>()
        / n;
    mse / var
}

/// The tuned configuration of the paper's cross experiment.
pub fn cross_tuned() -> LwprConfig {
    LwprConfig {
        init_d: MatrixSpec::Scalar(50.0),
        init_alpha: MatrixSpec::Scalar(250.0),
        w_gen: 0.2,
        ..LwprConfig::default()
    }
}

/// Trains a fresh model on `n` noisy cross samples (seed `seed`) and returns the test
/// nMSE on the grid, with the final RF count.
pub fn cross_run(config: LwprConfig, n: usize, seed: u64) -> (f64, usize) {
    let mut model = Lwpr::new(config, 2, 1).unwrap();
    let mut rng = Rng::new(seed);
    for _ in 0..n {
        let x = [rng.range(-1.0, 1.0), rng.range(-1.0, 1.0)];
        let y = cross(x[0], x[1]) + 0.1 * rng.normal();
        model.update(&x, &[y]).unwrap();
    }
    let grid = cross_grid();
    let mut pred = Vec::with_capacity(grid.len());
    let mut y = [0.0];
    for (x, _) in &grid {
        model.predict(x, &mut y).unwrap();
        pred.push(y[0]);
    }
    let truth: Vec<f64> = grid.iter().map(|g| g.1).collect();
    (nmse(&pred, &truth), model.total_rfs())
}

/// Median of a small sample.
pub fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(|a, b| a.partial_cmp(b).unwrap());
    let n = v.len();
    if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    }
}
