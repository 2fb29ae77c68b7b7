//! What the multi-output models share: input validation, normalisation and the prior
//! mean. A model with `n_out` outputs is `n_out` single-output GPs on normalised
//! inputs `x / norm_in`, each learning the normalised residual `(y_j - m_j(x)) / norm_out_j`.

use serde::{Deserialize, Serialize};

use crate::config::GpConfig;
use crate::error::{GpError, Result, check_finite, check_len, check_vector, invalid_model};
use crate::limits::{MAX_MAGNITUDE, MAX_NORM, MIN_NORM, check_dims};
use crate::normalise::Normaliser;
use crate::prior::SharedPrior;

/// Dimensions, normalisation and the (not serialised) prior of a model.
#[derive(Clone, Serialize, Deserialize)]
pub struct Frontend {
    pub n_in: usize,
    pub n_out: usize,
    pub norm: Normaliser,
    #[serde(skip)]
    pub prior: Option<SharedPrior>,
}

impl std::fmt::Debug for Frontend {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Frontend")
            .field("n_in", &self.n_in)
            .field("n_out", &self.n_out)
            .field("norm", &self.norm)
            .field("prior", &self.prior.is_some())
            .finish()
    }
}

impl Frontend {
    pub fn new(cfg: &GpConfig, n_in: usize, n_out: usize) -> Result<Self> {
        cfg.validate()?;
        check_dims(n_in, n_out)?;
        Ok(Self {
            n_in,
            n_out,
            norm: Normaliser::from_config(cfg, n_in, n_out)?,
            prior: None,
        })
    }

    /// Validates `x` and writes `x / norm_in` into `xs`.
    pub fn input(&self, x: &[f64], xs: &mut [f64]) -> Result<()> {
        check_vector("x", x, self.n_in)?;
        self.norm.input(x, xs);
        Ok(())
    }

    /// As [`Frontend::input`] for a training sample: also `|x_d|` and `|x_d / norm_in_d|`
    /// at most [`MAX_MAGNITUDE`]. Allocation-free.
    pub fn training_input(&self, x: &[f64], xs: &mut [f64]) -> Result<()> {
        self.input(x, xs)?;
        for (index, (&v, &n)) in x.iter().zip(xs.iter()).enumerate() {
            if !(v.abs() <= MAX_MAGNITUDE && n.abs() <= MAX_MAGNITUDE) {
                return Err(GpError::TooLarge {
                    name: "x",
                    index,
                    value: v,
                    normalised: n,
                    limit: MAX_MAGNITUDE,
                });
            }
        }
        Ok(())
    }

    /// Checks that the predictions are finite (`NonFiniteResult` otherwise).
    pub fn check_results(&self, mean_out: &[f64], var_out: Option<&[f64]>) -> Result<()> {
        for (name, v) in [("mean_out", Some(mean_out)), ("var_out", var_out)] {
            if let Some(v) = v
                && let Some(index) = v.iter().position(|a| !a.is_finite())
            {
                return Err(GpError::NonFiniteResult {
                    name,
                    index,
                    value: v[index],
                });
            }
        }
        Ok(())
    }

    /// Validates a loaded front end (`path` names it in errors).
    pub fn validate(&self, path: &str) -> Result<()> {
        check_dims(self.n_in, self.n_out)
            .map_err(|e| invalid_model(format!("{path}.n_in/n_out"), e.to_string()))?;
        for (field, v, n) in [
            ("norm_in", &self.norm.norm_in, self.n_in),
            ("norm_out", &self.norm.norm_out, self.n_out),
        ] {
            if v.len() != n {
                return Err(invalid_model(
                    format!("{path}.norm.{field}"),
                    format!("has {} values, expected {n}", v.len()),
                ));
            }
            if let Some(i) = v.iter().position(|a| !(MIN_NORM..=MAX_NORM).contains(a)) {
                return Err(invalid_model(
                    format!("{path}.norm.{field}[{i}]"),
                    format!("{} is not in MIN_NORM..=MAX_NORM", v[i]),
                ));
            }
        }
        Ok(())
    }

    /// The first checks of a loaded model: its configuration, then this front end.
    pub fn validate_with_config(&self, cfg: &GpConfig) -> Result<()> {
        cfg.validate()
            .map_err(|e| invalid_model("config", e.to_string()))?;
        self.validate("front")
    }

    /// The checks of a loaded model that tie the front end to the configuration: the
    /// normaliser is the configuration's, and there are `n_out` per-output models.
    pub fn validate_against(&self, cfg: &GpConfig, outputs: usize) -> Result<()> {
        match Normaliser::from_config(cfg, self.n_in, self.n_out) {
            Ok(norm) if norm == self.norm => {}
            _ => {
                return Err(invalid_model(
                    "front.norm",
                    "does not match norm_in / norm_out of the configuration",
                ));
            }
        }
        if outputs != self.n_out {
            return Err(invalid_model(
                "outputs",
                format!("has {outputs} outputs, expected n_out = {}", self.n_out),
            ));
        }
        Ok(())
    }

    /// The prior mean at the raw input `x` into `m` (zero without a prior), or the
    /// caller's values `given`; checked to be finite.
    pub fn prior_mean(&self, x: &[f64], given: Option<&[f64]>, m: &mut [f64]) -> Result<()> {
        match given {
            Some(g) => {
                check_vector("prior", g, self.n_out)?;
                m.copy_from_slice(g);
            }
            None => match &self.prior {
                Some(p) => {
                    p.mean(x, m);
                    check_finite("prior mean m(x)", m)?;
                }
                None => m.fill(0.0),
            },
        }
        Ok(())
    }

    /// Validates `x`, `y` and the prior; writes the normalised input into `xs`, the
    /// normalised residuals into `r`. Everything finite, and inputs, targets and
    /// their normalised values at most [`MAX_MAGNITUDE`]. Allocation-free.
    pub fn residuals(
        &self,
        x: &[f64],
        y: &[f64],
        given: Option<&[f64]>,
        xs: &mut [f64],
        r: &mut [f64],
    ) -> Result<()> {
        self.training_input(x, xs)?;
        check_vector("y", y, self.n_out)?;
        self.prior_mean(x, given, r)?;
        for ((r, &y), s) in r.iter_mut().zip(y).zip(&self.norm.norm_out) {
            *r = (y - *r) / s;
        }
        for (index, (&v, &n)) in y.iter().zip(r.iter()).enumerate() {
            if !(v.abs() <= MAX_MAGNITUDE && n.abs() <= MAX_MAGNITUDE) {
                return Err(GpError::TooLarge {
                    name: "y",
                    index,
                    value: v,
                    normalised: n,
                    limit: MAX_MAGNITUDE,
                });
            }
        }
        Ok(())
    }

    /// Checks the lengths of prediction outputs.
    pub fn check_outputs(&self, mean_out: &[f64], var_out: Option<&[f64]>) -> Result<()> {
        check_len("mean_out", mean_out.len(), self.n_out)?;
        if let Some(v) = var_out {
            check_len("var_out", v.len(), self.n_out)?;
        }
        Ok(())
    }

    /// Validates a batch (`N x n_in` inputs, `N x n_out` targets, rows are samples) and
    /// returns the row-major normalised inputs and the per-output normalised residuals.
    pub fn batch(
        &self,
        x: &nalgebra::DMatrix<f64>,
        y: &nalgebra::DMatrix<f64>,
    ) -> Result<(Vec<f64>, Vec<Vec<f64>>)> {
        let n = x.nrows();
        if n == 0 {
            return Err(GpError::InvalidData("the batch is empty".into()));
        }
        if x.ncols() != self.n_in || y.ncols() != self.n_out || y.nrows() != n {
            return Err(GpError::InvalidData(format!(
                "inputs are {}x{} and targets {}x{}; expected Nx{} and Nx{}",
                x.nrows(),
                x.ncols(),
                y.nrows(),
                y.ncols(),
                self.n_in,
                self.n_out
            )));
        }
        let mut xs = vec![0.0; n * self.n_in];
        let mut res = vec![vec![0.0; n]; self.n_out];
        let mut row = vec![0.0; self.n_in];
        let mut yrow = vec![0.0; self.n_out];
        let mut r = vec![0.0; self.n_out];
        for i in 0..n {
            for d in 0..self.n_in {
                row[d] = x[(i, d)];
            }
            for j in 0..self.n_out {
                yrow[j] = y[(i, j)];
            }
            self.residuals(
                &row,
                &yrow,
                None,
                &mut xs[i * self.n_in..(i + 1) * self.n_in],
                &mut r,
            )
            .map_err(|e| GpError::InvalidData(format!("row {i}: {e}")))?;
            for j in 0..self.n_out {
                res[j][i] = r[j];
            }
        }
        Ok((xs, res))
    }
}
