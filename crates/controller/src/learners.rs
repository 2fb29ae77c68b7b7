//! The learners as [`InverseModel`]s, and the rigid-body model as their prior.
//!
//! * [`LwprModel`]: LWPR (thesis 3.2.1). With a prior attached, predictions go through
//!   Algorithm 4 (`query`): where no receptive field covers the query, one is created
//!   there from the prior's first-order expansion.
//! * [`SogpModel`], [`SpgpModel`]: sparse GPs (3.2.4-3.2.5) whose prior mean function is
//!   the prior (5.3); their hyperparameter learning runs as bounded background steps.
//! * [`RbdPrior`]: the rigid-body model (full, or gravity only) in the form both learner
//!   crates take, evaluated without allocation (its workspace sits behind a mutex, which
//!   never allocates to lock).

use std::sync::{Arc, Mutex};

use invdyn_dynamics::Model;
use invdyn_lwpr::{Lwpr, LwprError};
use invdyn_sogp::{Sogp, Spgp};

use crate::error::{ControlError, Result};
use crate::inverse_model::{InverseModel, Output, RbdModel};

/// The rigid-body model (or its gravity part) as a learner prior, mapping
/// `[q, qd, qdd]` to torques (or voltages).
pub struct RbdPrior {
    inner: Mutex<RbdModel>,
}

impl RbdPrior {
    /// A prior from `model` (edit it first: `gravity_only()` for the gravity prior).
    pub fn new(model: Model, output: Output) -> Result<Arc<Self>> {
        Ok(Arc::new(Self {
            inner: Mutex::new(RbdModel::new(model, output)?),
        }))
    }

    fn eval(&self, x: &[f64], y: &mut [f64]) {
        let ok = match self.inner.lock() {
            Ok(mut m) => m.predict(x, y).is_ok(),
            Err(_) => false,
        };
        if !ok {
            // The learners check the prior's output and refuse non-finite values.
            y.fill(f64::NAN);
        }
    }
}

impl invdyn_lwpr::Prior for RbdPrior {
    fn value(&self, x: &[f64], y: &mut [f64]) {
        self.eval(x, y);
    }
    /// The slope of [`RbdModel::slope`] (Coulomb friction excluded), so that LWPR does
    /// not difference the friction's jump at `qd = 0`.
    fn slope(&self, x: &[f64], jac: &mut [f64]) -> bool {
        match self.inner.lock() {
            Ok(mut m) => m.slope(x, jac).is_ok() && jac.iter().all(|v| v.is_finite()),
            Err(_) => false,
        }
    }
}

impl invdyn_sogp::PriorMean for RbdPrior {
    fn mean(&self, x: &[f64], out: &mut [f64]) {
        self.eval(x, out);
    }
}

/// Shares one `RbdPrior` with the LWPR crate (which takes `Arc<dyn Prior>`).
pub fn lwpr_prior(p: &Arc<RbdPrior>) -> Arc<dyn invdyn_lwpr::Prior> {
    p.clone()
}

/// Shares one `RbdPrior` with the GP crate.
pub fn gp_prior(p: &Arc<RbdPrior>) -> invdyn_sogp::SharedPrior {
    p.clone()
}

fn learner_err(learner: &'static str, e: impl std::fmt::Display) -> ControlError {
    ControlError::Learner {
        learner,
        message: e.to_string(),
    }
}

/// A GP learner's update error: a refusal (the model is unchanged) becomes
/// [`ControlError::Refused`] without allocating; anything else is a learner error.
fn gp_update_err(learner: &'static str, e: invdyn_sogp::GpError) -> ControlError {
    match e.refusal_reason() {
        Some(reason) => ControlError::Refused { learner, reason },
        None => learner_err(learner, e),
    }
}

/// LWPR as an inverse model.
pub struct LwprModel {
    lwpr: Lwpr,
    /// Scratch of [`InverseModel::predict_with_uncertainty`]: largest activations.
    max_w: Vec<f64>,
}

impl LwprModel {
    /// Wraps a model (attach its prior first with `Lwpr::set_shared_prior`).
    pub fn new(lwpr: Lwpr) -> Self {
        let max_w = vec![0.0; lwpr.n_out()];
        Self { lwpr, max_w }
    }
    /// The wrapped model.
    pub fn lwpr(&self) -> &Lwpr {
        &self.lwpr
    }
}

impl InverseModel for LwprModel {
    fn as_any(&self) -> Option<&dyn std::any::Any> {
        Some(self)
    }
    fn name(&self) -> &'static str {
        "lwpr"
    }
    fn input_dim(&self) -> usize {
        self.lwpr.n_in()
    }
    fn output_dim(&self) -> usize {
        self.lwpr.n_out()
    }
    fn predict(&mut self, x: &[f64], y: &mut [f64]) -> Result<()> {
        if self.lwpr.has_prior() {
            self.lwpr
                .query(x, y)
                .map(|_| ())
                .map_err(|e| learner_err("lwpr", e))
        } else {
            self.lwpr.predict(x, y).map_err(|e| learner_err("lwpr", e))
        }
    }
    fn learns(&self) -> bool {
        true
    }
    fn reports_uncertainty(&self) -> bool {
        true
    }
    /// `std_j = conf_j / sqrt(max_w_j)` from [`Lwpr::predict_with_confidence`]
    /// (infinite where no trusted receptive field is active or none is activated at
    /// all). With a prior, Algorithm 4 runs first (as in [`InverseModel::predict`]), so
    /// that uncovered queries get their prior-initialised fields; the prediction is then
    /// the confidence pass's (the same mean).
    fn predict_with_uncertainty(
        &mut self,
        x: &[f64],
        y: &mut [f64],
        std: &mut [f64],
    ) -> Result<bool> {
        if self.lwpr.has_prior() {
            self.lwpr.query(x, y).map_err(|e| learner_err("lwpr", e))?;
        }
        let n = self.lwpr.n_out();
        if std.len() != n || self.max_w.len() != n {
            return Err(ControlError::BadInput {
                name: "std",
                reason: "wrong length",
            });
        }
        self.lwpr
            .predict_with_confidence(x, y, std, &mut self.max_w)
            .map_err(|e| learner_err("lwpr", e))?;
        for (s, w) in std.iter_mut().zip(&self.max_w) {
            // conf = inf or max_w = 0: nothing known (inf / x and x / 0 are inf).
            *s = if *w > 0.0 {
                *s / w.sqrt()
            } else {
                f64::INFINITY
            };
        }
        Ok(true)
    }
    fn update(&mut self, x: &[f64], y: &[f64]) -> Result<()> {
        self.lwpr.update(x, y).map(|_| ()).map_err(|e| match e {
            // Refused, the model unchanged: counted by the controller, no allocation.
            LwprError::NonFinite { .. } => ControlError::Refused {
                learner: "lwpr",
                reason: "a value is not finite",
            },
            LwprError::TooLarge { .. } => ControlError::Refused {
                learner: "lwpr",
                reason: "a value is too large (MAX_MAGNITUDE)",
            },
            LwprError::NonFiniteUpdate { .. } => ControlError::Refused {
                learner: "lwpr",
                reason: "the update would not be finite (rolled back)",
            },
            other => learner_err("lwpr", other),
        })
    }
}

/// A GP's latent variances, in place, as standard deviations (round-off below zero as 0).
fn variance_to_std(v: &mut [f64]) {
    for s in v.iter_mut() {
        *s = s.max(0.0).sqrt();
    }
}

/// SOGP as an inverse model; background work is its online hyperparameter learning.
pub struct SogpModel {
    sogp: Sogp,
}

impl SogpModel {
    /// Wraps a model (attach its prior first with `Sogp::set_prior`).
    pub fn new(sogp: Sogp) -> Self {
        Self { sogp }
    }
    /// The wrapped model.
    pub fn sogp(&self) -> &Sogp {
        &self.sogp
    }
}

impl InverseModel for SogpModel {
    fn as_any(&self) -> Option<&dyn std::any::Any> {
        Some(self)
    }
    fn name(&self) -> &'static str {
        "sogp"
    }
    fn input_dim(&self) -> usize {
        self.sogp.n_in()
    }
    fn output_dim(&self) -> usize {
        self.sogp.n_out()
    }
    fn predict(&mut self, x: &[f64], y: &mut [f64]) -> Result<()> {
        self.sogp
            .predict_mean(x, y)
            .map_err(|e| learner_err("sogp", e))
    }
    fn learns(&self) -> bool {
        true
    }
    fn update(&mut self, x: &[f64], y: &[f64]) -> Result<()> {
        self.sogp.update(x, y).map_err(|e| gp_update_err("sogp", e))
    }
    fn reports_uncertainty(&self) -> bool {
        true
    }
    /// The predictive mean (with the prior mean, if any) and the square root of the
    /// latent predictive variance (observation noise left out: see [`crate::blend`]).
    fn predict_with_uncertainty(
        &mut self,
        x: &[f64],
        y: &mut [f64],
        std: &mut [f64],
    ) -> Result<bool> {
        self.sogp
            .predict(x, y, std)
            .map_err(|e| learner_err("sogp", e))?;
        variance_to_std(std);
        Ok(true)
    }
    fn background_step(&mut self) -> Result<bool> {
        Ok(self.sogp.learn_step().is_some())
    }
    fn has_background_work(&self) -> bool {
        self.sogp.config().optimise
    }
}

/// SPGP (FITC) as an inverse model, updated incrementally; background work is its
/// bounded re-optimisation.
pub struct SpgpModel {
    spgp: Spgp,
}

impl SpgpModel {
    /// Wraps a model (fitted on initial data or not; attach its prior first).
    pub fn new(spgp: Spgp) -> Self {
        Self { spgp }
    }
    /// The wrapped model.
    pub fn spgp(&self) -> &Spgp {
        &self.spgp
    }
}

impl InverseModel for SpgpModel {
    fn as_any(&self) -> Option<&dyn std::any::Any> {
        Some(self)
    }
    fn name(&self) -> &'static str {
        "spgp"
    }
    fn input_dim(&self) -> usize {
        self.spgp.n_in()
    }
    fn output_dim(&self) -> usize {
        self.spgp.n_out()
    }
    fn predict(&mut self, x: &[f64], y: &mut [f64]) -> Result<()> {
        self.spgp
            .predict_mean(x, y)
            .map_err(|e| learner_err("spgp", e))
    }
    fn learns(&self) -> bool {
        true
    }
    fn update(&mut self, x: &[f64], y: &[f64]) -> Result<()> {
        self.spgp.update(x, y).map_err(|e| gp_update_err("spgp", e))
    }
    fn reports_uncertainty(&self) -> bool {
        true
    }
    /// The predictive mean (with the prior mean, if any) and the square root of the
    /// latent predictive variance (observation noise left out: see [`crate::blend`]).
    fn predict_with_uncertainty(
        &mut self,
        x: &[f64],
        y: &mut [f64],
        std: &mut [f64],
    ) -> Result<bool> {
        self.spgp
            .predict(x, y, std)
            .map_err(|e| learner_err("spgp", e))?;
        variance_to_std(std);
        Ok(true)
    }
    fn background_step(&mut self) -> Result<bool> {
        Ok(self.spgp.learn_step().is_some())
    }
    fn has_background_work(&self) -> bool {
        self.spgp.config().optimise
    }
}
