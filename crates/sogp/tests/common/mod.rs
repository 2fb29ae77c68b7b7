//! Shared helpers of the integration tests: a seeded generator and test functions.
#![allow(dead_code)]

use nalgebra::DMatrix;

/// SplitMix64, so that test data do not depend on any crate's RNG.
pub struct Rng(u64);

impl Rng {
    pub fn new(seed: u64) -> Self {
        Self(seed)
    }
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    /// Uniform in [lo, hi).
    pub fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * ((self.next_u64() >> 11) as f64 / (1u64 << 53) as f64)
    }
    /// Standard normal (Box-Muller).
    pub fn normal(&mut self) -> f64 {
        let u1 = self.uniform(1e-300, 1.0);
        let u2 = self.uniform(0.0, 1.0);
        (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
    }
}

/// `n` uniform points in `[lo, hi]^d` as an `n x d` matrix.
pub fn uniform_points(rng: &mut Rng, n: usize, d: usize, lo: f64, hi: f64) -> DMatrix<f64> {
    DMatrix::from_fn(n, d, |_, _| rng.uniform(lo, hi))
}

/// A smooth 2-D test function.
pub fn f2(x: &[f64]) -> f64 {
    (1.5 * x[0]).sin() + 0.5 * (x[1] * x[0]).cos() + 0.2 * x[1]
}

/// Applies `f` to every row of `x` (plus Gaussian noise of standard deviation `sd`).
pub fn targets(
    rng: &mut Rng,
    x: &DMatrix<f64>,
    sd: f64,
    f: impl Fn(&[f64]) -> f64,
) -> DMatrix<f64> {
    let mut row = vec![0.0; x.ncols()];
    DMatrix::from_fn(x.nrows(), 1, |i, _| {
        for d in 0..x.ncols() {
            row[d] = x[(i, d)];
        }
        f(&row) + sd * rng.normal()
    })
}

/// Row `i` of `x`.
pub fn row(x: &DMatrix<f64>, i: usize) -> Vec<f64> {
    (0..x.ncols()).map(|d| x[(i, d)]).collect()
}

/// Largest absolute difference.
pub fn max_diff(a: &[f64], b: &[f64]) -> f64 {
    assert_eq!(a.len(), b.len());
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max)
}
