//! Ordinary least squares with an intercept, the baseline of `invdyn fit`.

use std::time::Instant;

use nalgebra::DMatrix;
use serde_json::{Value, json};

use super::FitError;
use super::data::Split;
use super::learner::FitModel;

/// `y = W^T [x; 1]` fitted by least squares (SVD, so rank-deficient inputs are fine).
pub struct LinearFit {
    n_in: usize,
    n_out: usize,
    x: Vec<f64>,
    y: Vec<f64>,
    rows: usize,
    epoch_rows: usize,
    weights: Option<DMatrix<f64>>,
    fit_ns: u64,
}

impl LinearFit {
    /// An unfitted model for the data's columns.
    pub fn new(data: &Split) -> Self {
        Self {
            n_in: data.input_names.len(),
            n_out: data.target_names.len(),
            x: Vec::new(),
            y: Vec::new(),
            rows: 0,
            epoch_rows: data.rows(),
            weights: None,
            fit_ns: 0,
        }
    }
}

impl FitModel for LinearFit {
    fn name(&self) -> &'static str {
        "linear"
    }
    fn update(&mut self, x: &[f64], y: &[f64]) -> Result<(), FitError> {
        if self.rows < self.epoch_rows {
            self.x.extend_from_slice(x);
            self.x.push(1.0);
            self.y.extend_from_slice(y);
            self.rows += 1;
        }
        Ok(())
    }
    fn end_training(&mut self) -> Result<(), FitError> {
        let t = Instant::now();
        let a = DMatrix::from_row_slice(self.rows, self.n_in + 1, &self.x);
        let b = DMatrix::from_row_slice(self.rows, self.n_out, &self.y);
        let w = a
            .svd(true, true)
            .solve(&b, 1e-12)
            .map_err(|e| FitError::Learner {
                model: "linear",
                message: e.to_string(),
            })?;
        self.weights = Some(w);
        self.fit_ns = t.elapsed().as_nanos() as u64;
        Ok(())
    }
    fn update_us_override(&self) -> Option<f64> {
        Some(self.fit_ns as f64 / 1e3 / self.epoch_rows.max(1) as f64)
    }
    fn predict(&mut self, x: &[f64], y: &mut [f64]) -> Result<(), FitError> {
        let w = self.weights.as_ref().ok_or_else(|| FitError::Learner {
            model: "linear",
            message: "not fitted".into(),
        })?;
        for (j, out) in y.iter_mut().enumerate() {
            *out = w[(self.n_in, j)] + (0..self.n_in).map(|i| w[(i, j)] * x[i]).sum::<f64>();
        }
        Ok(())
    }
    fn size(&self) -> Value {
        json!({ "unit": "coefficients per output", "per_output": vec![self.n_in + 1; self.n_out] })
    }
    fn to_json(&self) -> Result<String, FitError> {
        Ok(
            json!({ "model": "linear", "weights_with_intercept_last": self.weights_by_output() })
                .to_string(),
        )
    }
    fn first_non_finite(&self) -> Option<(String, f64)> {
        super::finite::first_non_finite(&self.weights_by_output())
            .map(|(p, v)| (format!("weights_with_intercept_last{p}"), v))
    }
}

impl LinearFit {
    /// Per output, the input weights and then the intercept (`None` before fitting).
    fn weights_by_output(&self) -> Option<Vec<Vec<f64>>> {
        self.weights.as_ref().map(|w| {
            (0..self.n_out)
                .map(|j| (0..=self.n_in).map(|i| w[(i, j)]).collect::<Vec<_>>())
                .collect::<Vec<_>>()
        })
    }
}
