//! The Gaussian-process learners of invdyn-sogp for `invdyn fit`.
//!
//! * SOGP is online: the first epoch goes through `Sogp::fit` (which first picks the
//!   hyperparameters that the configuration leaves open from the whole batch, then
//!   streams the rows in order, taking a learning step every `learn_every` samples);
//!   later epochs stream the reshuffled rows through `update` with the same learning
//!   cadence. `update_us` is then the mean time per sample of the first epoch.
//! * SPGP and GPR are batch learners: the rows are collected and fitted once
//!   (hyperparameters, and SPGP's pseudo-inputs, learned by NCG when `optimise`); extra
//!   epochs add nothing. `update_us` is the fit time divided by the number of rows.

use std::path::Path;
use std::time::Instant;

use invdyn_sogp::{GpConfig, Gpr, Sogp, Spgp};
use nalgebra::DMatrix;
use serde_json::{Value, json};

use super::data::Split;
use super::learner::{FitModel, ModelKind};
use super::{FitError, MAX_GP_CAPACITY, MAX_GP_MATRIX_ENTRIES, MAX_GP_WINDOW};

enum Inner {
    Sogp(Sogp),
    Spgp(Spgp),
    Gpr(Gpr),
}

/// SOGP, SPGP or GPR for `invdyn fit`.
pub struct GpFit {
    inner: Inner,
    n_in: usize,
    n_out: usize,
    learn_every: usize,
    x: Vec<f64>,
    y: Vec<f64>,
    rows: usize,
    epoch_rows: usize,
    fitted: bool,
    fit_ns: u64,
}

fn gp_err(e: invdyn_sogp::GpError) -> FitError {
    FitError::Learner {
        model: "gp",
        message: e.to_string(),
    }
}

/// Checks the sizes of a GP configuration against the data (`rows` training rows) and
/// the documented limits before anything is allocated: a `capacity` is at most the rows
/// (a GP holds no more distinct points than it is given) and [`MAX_GP_CAPACITY`], a
/// `window` at most [`MAX_GP_WINDOW`], and the largest matrix of the fit (an exact GP's
/// `rows x rows`, SPGP's `rows x capacity`) at most [`MAX_GP_MATRIX_ENTRIES`].
fn check_sizes(kind: ModelKind, cfg: &GpConfig, rows: usize) -> Result<(), FitError> {
    let name = kind_name(kind);
    if let Some(c) = cfg.capacity {
        if c == 0 {
            return Err(FitError::Config(format!(
                "{name}: `capacity` must be at least 1"
            )));
        }
        if c > rows {
            return Err(FitError::Config(format!(
                "{name}: `capacity` = {c} is more than the {rows} training rows; a GP holds at \
                 most one point per row (use at most {rows})"
            )));
        }
        if c > MAX_GP_CAPACITY {
            return Err(FitError::Config(format!(
                "{name}: `capacity` = {c} is more than MAX_GP_CAPACITY = {MAX_GP_CAPACITY}"
            )));
        }
    }
    if let Some(w) = cfg.window
        && (w == 0 || w > MAX_GP_WINDOW)
    {
        return Err(FitError::Config(format!(
            "{name}: `window` = {w} must lie in 1..={MAX_GP_WINDOW} (MAX_GP_WINDOW)"
        )));
    }
    let entries = match kind {
        ModelKind::Gpr => rows.checked_mul(rows),
        ModelKind::Spgp => rows.checked_mul(cfg.capacity.unwrap_or(35)),
        _ => Some(0),
    };
    if entries.is_none_or(|e| e > MAX_GP_MATRIX_ENTRIES) {
        return Err(FitError::Config(format!(
            "{name} on {rows} training rows needs a {rows} x {} matrix, more than \
             MAX_GP_MATRIX_ENTRIES = {MAX_GP_MATRIX_ENTRIES} entries; use fewer rows{}",
            if kind == ModelKind::Gpr {
                rows
            } else {
                cfg.capacity.unwrap_or(35)
            },
            if kind == ModelKind::Gpr {
                " or a sparse GP (sogp, spgp)"
            } else {
                " or a smaller capacity"
            }
        )));
    }
    Ok(())
}

fn kind_name(kind: ModelKind) -> &'static str {
    match kind {
        ModelKind::Sogp => "sogp",
        ModelKind::Spgp => "spgp",
        _ => "gpr",
    }
}

impl GpFit {
    /// Reads the configuration (TOML with the keys of `GpConfig`) and builds the model.
    pub fn new(kind: ModelKind, config: Option<&Path>, data: &Split) -> Result<Self, FitError> {
        let cfg = match config {
            Some(p) => {
                let text = std::fs::read_to_string(p)
                    .map_err(|e| FitError::Config(format!("{}: {e}", p.display())))?;
                GpConfig::from_toml_str(&text).map_err(|e| FitError::Config(e.to_string()))?
            }
            None => GpConfig::default(),
        };
        let (n_in, n_out) = (data.input_names.len(), data.target_names.len());
        check_sizes(kind, &cfg, data.rows())?;
        let learn_every = cfg.learn_every.max(1);
        let conf = |e: invdyn_sogp::GpError| FitError::Config(e.to_string());
        let inner = match kind {
            ModelKind::Sogp => Inner::Sogp(Sogp::new(cfg, n_in, n_out).map_err(conf)?),
            ModelKind::Spgp => Inner::Spgp(Spgp::new(cfg, n_in, n_out).map_err(conf)?),
            _ => Inner::Gpr(Gpr::new(cfg, n_in, n_out).map_err(conf)?),
        };
        Ok(Self {
            inner,
            n_in,
            n_out,
            learn_every,
            x: Vec::new(),
            y: Vec::new(),
            rows: 0,
            epoch_rows: data.rows(),
            fitted: false,
            fit_ns: 0,
        })
    }

    fn batch_fit(&mut self) -> Result<(), FitError> {
        let x = DMatrix::from_row_slice(self.rows, self.n_in, &self.x);
        let y = DMatrix::from_row_slice(self.rows, self.n_out, &self.y);
        let t = Instant::now();
        match &mut self.inner {
            Inner::Sogp(m) => m.fit(&x, &y).map(|_| ()),
            Inner::Spgp(m) => m.fit(&x, &y).map(|_| ()),
            Inner::Gpr(m) => m.fit(&x, &y).map(|_| ()),
        }
        .map_err(gp_err)?;
        self.fit_ns = t.elapsed().as_nanos() as u64;
        self.fitted = true;
        Ok(())
    }
}

impl FitModel for GpFit {
    fn name(&self) -> &'static str {
        match self.inner {
            Inner::Sogp(_) => "sogp",
            Inner::Spgp(_) => "spgp",
            Inner::Gpr(_) => "gpr",
        }
    }

    fn update(&mut self, x: &[f64], y: &[f64]) -> Result<(), FitError> {
        if let (Inner::Sogp(m), true) = (&mut self.inner, self.fitted) {
            // Later epochs: online updates with the learning cadence of `Sogp::fit`.
            m.update(x, y).map_err(gp_err)?;
            self.rows += 1;
            if self.rows.is_multiple_of(self.learn_every) {
                m.learn_step();
            }
            return Ok(());
        }
        if self.rows < self.epoch_rows {
            self.x.extend_from_slice(x);
            self.y.extend_from_slice(y);
            self.rows += 1;
            if self.rows == self.epoch_rows && matches!(self.inner, Inner::Sogp(_)) {
                self.batch_fit()?;
            }
        }
        Ok(())
    }

    fn end_training(&mut self) -> Result<(), FitError> {
        if !self.fitted {
            self.batch_fit()?;
        }
        if let Inner::Sogp(m) = &mut self.inner {
            m.apply_learned_now();
        }
        Ok(())
    }

    fn update_us_override(&self) -> Option<f64> {
        Some(self.fit_ns as f64 / 1e3 / self.epoch_rows.max(1) as f64)
    }

    fn predict(&mut self, x: &[f64], y: &mut [f64]) -> Result<(), FitError> {
        match &self.inner {
            Inner::Sogp(m) => m.predict_mean(x, y),
            Inner::Spgp(m) => m.predict_mean(x, y),
            Inner::Gpr(m) => m.predict_mean(x, y),
        }
        .map_err(gp_err)
    }

    fn size(&self) -> Value {
        match &self.inner {
            Inner::Sogp(m) => json!({
                "unit": "basis vectors per output",
                "per_output": m.stats().outputs.iter().map(|o| o.basis_vectors).collect::<Vec<_>>(),
            }),
            Inner::Spgp(m) => json!({
                "unit": "pseudo-inputs per output",
                "per_output": m.stats().outputs.iter().map(|o| o.pseudo_inputs).collect::<Vec<_>>(),
            }),
            Inner::Gpr(m) => {
                json!({ "unit": "training points", "per_output": vec![m.stats().points; self.n_out] })
            }
        }
    }

    fn to_json(&self) -> Result<String, FitError> {
        match &self.inner {
            Inner::Sogp(m) => m.to_json(),
            Inner::Spgp(m) => m.to_json(),
            Inner::Gpr(m) => m.to_json(),
        }
        .map_err(gp_err)
    }

    fn first_non_finite(&self) -> Option<(String, f64)> {
        use super::finite::first_non_finite;
        match &self.inner {
            Inner::Sogp(m) => first_non_finite(m),
            Inner::Spgp(m) => first_non_finite(m),
            Inner::Gpr(m) => first_non_finite(m),
        }
    }
}
