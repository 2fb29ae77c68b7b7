//! `invdyn fit`: train a learner on a CSV file and evaluate it on another.
//!
//! * [`data`]: reading CSV tables and splitting them into input and target columns;
//! * [`learner`]: the learners behind one interface ([`learner::FitModel`]);
//! * [`gp`]: SOGP, SPGP and GPR; [`linear`]: the least-squares baseline;
//! * [`report`]: the figures of a fit (per-target nMSE, times, size) and their printing.
//!
//! Online learners see the training rows in order for the first epoch, then reshuffled
//! with the seed for each further epoch. The nMSE of a target is the mean squared error
//! on the test file divided by the population variance of that test column.

pub mod data;
pub mod gp;
pub mod learner;
pub mod linear;
pub mod report;

use std::path::PathBuf;
use std::time::Instant;

use rand::SeedableRng;
use rand::rngs::Xoshiro256PlusPlus;
use rand::seq::SliceRandom;

pub use data::Table;
pub use learner::{FitModel, ModelKind};
pub use report::{FitReport, TargetScore};

/// Everything `invdyn fit` is asked to do.
#[derive(Debug, Clone)]
pub struct FitRequest {
    /// Which learner.
    pub model: ModelKind,
    /// Training CSV.
    pub train: PathBuf,
    /// Test CSV.
    pub test: PathBuf,
    /// Target columns; `None`: the columns whose names start with `y`.
    pub targets: Option<Vec<String>>,
    /// Learner configuration file (TOML).
    pub config: Option<PathBuf>,
    /// Passes over the training data.
    pub epochs: usize,
    /// Seed of the reshuffling (and of any random part of the learner).
    pub seed: u64,
    /// Where to save the trained model (JSON).
    pub save: Option<PathBuf>,
}

/// Errors of a fit: bad files, columns, configuration or a learner failure.
#[derive(Debug, thiserror::Error)]
pub enum FitError {
    /// A CSV file could not be read or is malformed.
    #[error("{path}: {message}")]
    Data {
        /// The file.
        path: String,
        /// What is wrong (names row and column).
        message: String,
    },
    /// The learner's configuration is invalid.
    #[error("config: {0}")]
    Config(String),
    /// The learner failed.
    #[error("{model}: {message}")]
    Learner {
        /// Which learner.
        model: &'static str,
        /// Its message.
        message: String,
    },
}

/// Trains and evaluates as requested.
pub fn fit(req: &FitRequest) -> Result<FitReport, FitError> {
    if req.epochs == 0 {
        return Err(FitError::Config("--epochs must be at least 1".into()));
    }
    let train = Table::read(&req.train)?;
    let test = Table::read(&req.test)?;
    let split = train.split(req.targets.as_deref(), &req.train)?;
    let test_split = test.select(&split.input_names, &split.target_names, &req.test)?;
    let mut model = learner::build(req.model, req.config.as_deref(), &split, req.seed)?;

    // Training.
    let n = split.rows();
    let mut order: Vec<usize> = (0..n).collect();
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(req.seed);
    let mut update_ns = Vec::with_capacity(n * req.epochs);
    let t0 = Instant::now();
    model.begin_training(&split)?;
    for epoch in 0..req.epochs {
        if epoch > 0 {
            order.shuffle(&mut rng);
        }
        for &r in &order {
            let t = Instant::now();
            model.update(split.input(r), split.target(r))?;
            update_ns.push(t.elapsed().as_nanos() as u64);
        }
    }
    model.end_training()?;
    let train_s = t0.elapsed().as_secs_f64();

    // Evaluation.
    let m = test_split.rows();
    let k = split.target_names.len();
    let mut pred = vec![0.0; k];
    let mut sq = vec![0.0; k];
    let mut predict_ns = Vec::with_capacity(m);
    for r in 0..m {
        let t = Instant::now();
        model.predict(test_split.input(r), &mut pred)?;
        predict_ns.push(t.elapsed().as_nanos() as u64);
        for (j, (p, y)) in pred.iter().zip(test_split.target(r)).enumerate() {
            sq[j] += (p - y).powi(2);
        }
    }
    let targets: Vec<TargetScore> = split
        .target_names
        .iter()
        .enumerate()
        .map(|(j, name)| {
            let col: Vec<f64> = (0..m).map(|r| test_split.target(r)[j]).collect();
            let mean = col.iter().sum::<f64>() / m as f64;
            let var = col.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / m as f64;
            let mse = sq[j] / m as f64;
            TargetScore {
                name: name.clone(),
                nmse: if var > 0.0 { mse / var } else { f64::NAN },
                mse,
            }
        })
        .collect();
    if let Some(path) = &req.save {
        model.save(path)?;
    }
    Ok(FitReport::new(
        model.name(),
        targets,
        train_s,
        model
            .update_us_override()
            .unwrap_or_else(|| median_us(&mut update_ns)),
        median_us(&mut predict_ns),
        model.size(),
        n * req.epochs,
        m,
    ))
}

fn median_us(v: &mut [u64]) -> f64 {
    if v.is_empty() {
        return 0.0;
    }
    v.sort_unstable();
    let mid = v.len() / 2;
    let ns = if v.len().is_multiple_of(2) {
        (v[mid - 1] + v[mid]) as f64 / 2.0
    } else {
        v[mid] as f64
    };
    ns / 1e3
}
