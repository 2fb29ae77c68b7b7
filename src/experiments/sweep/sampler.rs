//! The samples of a sweep: every dimension of every axis drawn by the sweep's sampler
//! (random, Latin hypercube or grid) from one seeded generator, so that the same
//! definition and seed give the same samples on any machine and backend.
//!
//! A dimension is one column: a per-joint axis has one per joint. A random or Latin
//! hypercube sample draws `u` in `[0, 1)` per dimension and maps it through the axis'
//! inverse CDF ([`Distribution::at`]); a Latin hypercube cuts each dimension into
//! `samples` strata and uses each once (McKay, Beckman and Conover 1979), in an
//! independent random order per dimension. A grid visits the Cartesian product of the
//! axes' values (the last dimension fastest), `repeats` times.

use rand::rngs::Xoshiro256PlusPlus;
use rand::{RngExt, SeedableRng};

use super::super::ExperimentError;
use super::definition::{Distribution, Sampler, Sweep, Target};

/// Sampled values a sweep may hold at most (samples times dimensions).
pub const MAX_VALUES: usize = 20_000_000;

/// One sample: its index, the seed of its runs, and one value per column.
#[derive(Debug, Clone, PartialEq)]
pub struct Sample {
    /// Position in the sweep, from 0.
    pub index: usize,
    /// The seed of every run of the sample.
    pub seed: u64,
    /// One value per column of [`columns`], in order.
    pub values: Vec<f64>,
}

/// The value columns of a sweep, axis by axis.
pub fn columns(sweep: &Sweep) -> Vec<String> {
    sweep.axes.iter().flat_map(|a| a.columns()).collect()
}

/// Every sample of the sweep, in order.
pub fn samples(sweep: &Sweep) -> Result<Vec<Sample>, ExperimentError> {
    let dims: Vec<&Distribution> = sweep
        .axes
        .iter()
        .flat_map(|a| std::iter::repeat_n(&a.distribution, a.width))
        .collect();
    let n = sweep.samples;
    if n.saturating_mul(dims.len().max(1)) > MAX_VALUES {
        return Err(ExperimentError::Config(format!(
            "{n} samples of {} columns are more than {MAX_VALUES} values",
            dims.len()
        )));
    }
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(sweep.file.seed);
    let values: Vec<Vec<f64>> = match sweep.file.sampler {
        Sampler::Random => (0..n)
            .map(|_| dims.iter().map(|d| d.at(rng.random::<f64>())).collect())
            .collect(),
        Sampler::LatinHypercube => {
            let mut v = vec![vec![0.0; dims.len()]; n];
            for (k, d) in dims.iter().enumerate() {
                let mut strata: Vec<usize> = (0..n).collect();
                // Fisher-Yates.
                for i in (1..n).rev() {
                    let j = rng.random_range(0..=i);
                    strata.swap(i, j);
                }
                for (i, s) in strata.iter().enumerate() {
                    let u = (*s as f64 + rng.random::<f64>()) / n as f64;
                    v[i][k] = d.at(u.min(1.0 - f64::EPSILON));
                }
            }
            v
        }
        Sampler::Grid => {
            let grids: Vec<&[f64]> = dims
                .iter()
                .map(|d| match d {
                    Distribution::Grid(g) => g.as_slice(),
                    // `Sweep` checks that a grid sweep has grids only.
                    _ => &[][..],
                })
                .collect();
            let product: usize = grids.iter().map(|g| g.len()).product();
            (0..n)
                .map(|i| {
                    let mut rest = i % product.max(1);
                    let mut row = vec![0.0; grids.len()];
                    for (k, g) in grids.iter().enumerate().rev() {
                        row[k] = g[rest % g.len()];
                        rest /= g.len();
                    }
                    row
                })
                .collect()
        }
    };
    let seed_col = seed_column(sweep);
    Ok(values
        .into_iter()
        .enumerate()
        .map(|(index, values)| Sample {
            index,
            seed: match seed_col {
                Some(c) => values[c].round() as u64,
                None => sweep.file.seed.wrapping_add(index as u64),
            },
            values,
        })
        .collect())
}

/// The column of the seed axis, if any.
fn seed_column(sweep: &Sweep) -> Option<usize> {
    let mut col = 0;
    for a in &sweep.axes {
        if a.target == Target::Seed {
            return Some(col);
        }
        col += a.width;
    }
    None
}
