//! Input and output normalisation (`norm_in`, `norm_out`), as in LWPR: inputs are
//! divided by `norm_in` and outputs by `norm_out` before anything else, so that the
//! hyperparameters live in normalised units.

use serde::{Deserialize, Serialize};

use crate::config::GpConfig;
use crate::error::{GpError, Result};

/// Per-dimension scales of inputs and outputs.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Normaliser {
    /// Divisors of the inputs.
    pub norm_in: Vec<f64>,
    /// Divisors of the outputs.
    pub norm_out: Vec<f64>,
}

impl Normaliser {
    /// From a configuration (missing scales are 1), checking their lengths.
    pub fn from_config(cfg: &GpConfig, n_in: usize, n_out: usize) -> Result<Self> {
        let pick = |field: &'static str, v: &Option<Vec<f64>>, n: usize| -> Result<Vec<f64>> {
            match v {
                None => Ok(vec![1.0; n]),
                Some(v) if v.len() == n => Ok(v.clone()),
                Some(v) if v.len() == 1 => Ok(vec![v[0]; n]),
                Some(v) => Err(GpError::InvalidConfig {
                    field,
                    reason: format!("has {} values, expected 1 or {n}", v.len()),
                }),
            }
        };
        Ok(Self {
            norm_in: pick("norm_in", &cfg.norm_in, n_in)?,
            norm_out: pick("norm_out", &cfg.norm_out, n_out)?,
        })
    }

    /// `out = x / norm_in`.
    #[inline]
    pub fn input(&self, x: &[f64], out: &mut [f64]) {
        for ((o, v), s) in out.iter_mut().zip(x).zip(&self.norm_in) {
            *o = v / s;
        }
    }
}
