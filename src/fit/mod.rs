//! `invdyn fit`: train a learner on a CSV file and evaluate it on another.
//!
//! * [`data`]: reading CSV tables and splitting them into input and target columns;
//! * [`learner`]: the learners behind one interface ([`learner::FitModel`]);
//! * [`gp`]: SOGP, SPGP and GPR; [`linear`]: the least-squares baseline;
//! * [`report`]: the figures of a fit (per-target nMSE, times, size) and their printing;
//! * [`finite`]: finding a non-finite number in a model before it is saved.
//!
//! Nothing non-finite leaves a fit: a prediction, an error or a score that is NaN or
//! infinite is an error naming the test row or the target, and `--save` refuses a model
//! holding a non-finite number (and writes the file atomically). The sizes a user sets
//! are checked before anything is allocated: rows x epochs against [`MAX_UPDATES`], GP
//! capacities and windows against the training rows and [`MAX_GP_CAPACITY`],
//! [`MAX_GP_WINDOW`], [`MAX_GP_MATRIX_ENTRIES`]; LWPR's sizes are checked by its crate.
//!
//! Online learners see the training rows in order for the first epoch, then reshuffled
//! with the seed for each further epoch. The nMSE of a target is the mean squared error
//! on the test file divided by the population variance of that test column.

pub mod data;
pub mod finite;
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
    /// A prediction, error, score or saved number would be NaN or infinite (names the
    /// test row or target, or the model's field).
    #[error("{0}")]
    NonFinite(String),
    /// The model could not be saved.
    #[error("cannot save the model to {path}: {message}")]
    Save {
        /// The `--save` path.
        path: String,
        /// What went wrong.
        message: String,
    },
}

/// Most training updates of one fit (training rows x `--epochs`), checked before
/// anything is allocated: 1e8 updates take minutes to hours for any learner here.
pub const MAX_UPDATES: usize = 100_000_000;

/// The median update time is taken over the first this many updates (their times are
/// stored; later updates are not timed).
pub const TIMED_UPDATES: usize = 1_000_000;

/// Largest GP `capacity` (SOGP basis vectors, SPGP pseudo-inputs, exact-GP points) of a
/// fit; a capacity is also at most the number of training rows, since a GP can hold no
/// more distinct points than it is given. The `M x M` matrices of 5,000 points are 200 MB
/// each.
pub const MAX_GP_CAPACITY: usize = 5_000;

/// Largest GP `window` (recent samples for online hyperparameter learning, SPGP's data
/// buffer) of a fit.
pub const MAX_GP_WINDOW: usize = 100_000;

/// Largest matrix a GP fit may need, in entries (25 million doubles, 200 MB): an exact GP
/// holds `rows x rows` (so it fits at most 5,000 rows), SPGP `rows x capacity`.
pub const MAX_GP_MATRIX_ENTRIES: usize = 25_000_000;

/// Trains and evaluates as requested.
pub fn fit(req: &FitRequest) -> Result<FitReport, FitError> {
    if req.epochs == 0 {
        return Err(FitError::Config("--epochs must be at least 1".into()));
    }
    let train = Table::read(&req.train)?;
    let test = Table::read(&req.test)?;
    let split = train.split(req.targets.as_deref(), &req.train)?;
    let test_split = test.select(&split.input_names, &split.target_names, &req.test)?;
    split.check_magnitudes(&req.train)?;
    test_split.check_magnitudes(&req.test)?;
    let n = split.rows();
    let updates = n
        .checked_mul(req.epochs)
        .filter(|u| *u <= MAX_UPDATES)
        .ok_or_else(|| {
            FitError::Config(format!(
                "--epochs {} x {n} training rows is more than MAX_UPDATES = {MAX_UPDATES} updates",
                req.epochs
            ))
        })?;
    let mut model = learner::build(req.model, req.config.as_deref(), &split, req.seed)?;

    // Training.
    let mut order: Vec<usize> = (0..n).collect();
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(req.seed);
    let mut update_ns = Vec::with_capacity(updates.min(TIMED_UPDATES));
    let t0 = Instant::now();
    model.begin_training(&split)?;
    for epoch in 0..req.epochs {
        if epoch > 0 {
            order.shuffle(&mut rng);
        }
        for &r in &order {
            if update_ns.len() < TIMED_UPDATES {
                let t = Instant::now();
                model.update(split.input(r), split.target(r))?;
                update_ns.push(t.elapsed().as_nanos() as u64);
            } else {
                model.update(split.input(r), split.target(r))?;
            }
        }
    }
    model.end_training()?;
    let train_s = t0.elapsed().as_secs_f64();

    // Evaluation: every prediction and every score must be finite.
    let m = test_split.rows();
    let k = split.target_names.len();
    let mut pred = vec![0.0; k];
    let mut sq = vec![0.0; k];
    let mut predict_ns = Vec::with_capacity(m);
    let test_path = req.test.display();
    for r in 0..m {
        let t = Instant::now();
        model.predict(test_split.input(r), &mut pred)?;
        predict_ns.push(t.elapsed().as_nanos() as u64);
        for (j, (p, y)) in pred.iter().zip(test_split.target(r)).enumerate() {
            let name = &split.target_names[j];
            if !p.is_finite() {
                return Err(FitError::NonFinite(format!(
                    "{test_path}: row {}: the {} model predicts {p} for target `{name}` \
                     (training data or configuration out of the model's numerical range)",
                    r + 1,
                    model.name()
                )));
            }
            sq[j] += (p - y).powi(2);
            if !sq[j].is_finite() {
                return Err(FitError::NonFinite(format!(
                    "{test_path}: row {}: the squared error of target `{name}` overflows \
                     (prediction {p:e}, target {y:e})",
                    r + 1
                )));
            }
        }
    }
    let mut targets = Vec::with_capacity(k);
    for (j, name) in split.target_names.iter().enumerate() {
        let col: Vec<f64> = (0..m).map(|r| test_split.target(r)[j]).collect();
        let mean = col.iter().sum::<f64>() / m as f64;
        let var = col.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / m as f64;
        let mse = sq[j] / m as f64;
        if !(var.is_finite() && var > 0.0) {
            return Err(FitError::NonFinite(format!(
                "{test_path}: target `{name}`: the test column's variance is {var:e}, so its \
                 nMSE (MSE / variance) is not a finite number{}",
                if var == 0.0 {
                    " (the column is constant)"
                } else {
                    " (the values are too large)"
                }
            )));
        }
        let nmse = mse / var;
        if !nmse.is_finite() {
            return Err(FitError::NonFinite(format!(
                "{test_path}: target `{name}`: nMSE = {mse:e} / {var:e} is not finite"
            )));
        }
        targets.push(TargetScore {
            name: name.clone(),
            nmse,
            mse,
        });
    }
    let report = FitReport::new(
        model.name(),
        targets,
        train_s,
        model
            .update_us_override()
            .unwrap_or_else(|| median_us(&mut update_ns)),
        median_us(&mut predict_ns),
        model.size(),
        updates,
        m,
    )
    .with_learner_notes(model.capacity_reached(), model.warnings());
    if !report.mean_nmse.is_finite() {
        return Err(FitError::NonFinite(format!(
            "the mean nMSE of the targets is {}",
            report.mean_nmse
        )));
    }
    if let Some(path) = &req.save {
        model.save(path)?;
    }
    Ok(report)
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
