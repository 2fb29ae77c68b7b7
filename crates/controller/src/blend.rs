//! Confidence-aware learned control: the learner's output blended with the prior by the
//! learner's own uncertainty.
//!
//! The thesis' learned controllers use the learner's prediction as it is: learned
//! feedforward `u = K_p e + K_d e' + f(q_d, qd_d, qdd_d)` (2.37-2.39, chapters 4 and 6)
//! and learned computed torque `u = f(q, qd, qdd_d + K_d e' + K_p e)` (2.41-2.42,
//! chapter 5). Where the learner has seen no data it predicts ~0 (LWPR without a prior,
//! a GP without a prior mean), so the arm is left to feedback alone: the thesis reports
//! that LWPR trained at 0.25 Hz "predicts zero and relies on feedback" beyond 0.3 Hz,
//! 1 kg and 10 % parameter error (4.3). Blending is the option the thesis does not have:
//! with [`Blend`] in [`crate::Schedule::blend`] the model term becomes, per joint `j`,
//!
//! ```text
//! w_j = s_j^2 / (s_j^2 + std_j(x)^2)                  (in [0, 1])
//! f_j = w_j f_learner,j(x) + (1 - w_j) f_prior,j(x)
//! ```
//!
//! at the law's input `x` (desired state for feedforward, `[q, qd, qdd_r]` for
//! computed torque), where `std_j` is the learner's uncertainty in output units
//! ([`InverseModel::predict_with_uncertainty`]), `s_j` the configured scale (the
//! uncertainty at which both get equal weight; N m or V) and `f_prior` the controller's
//! `fallback` model (the rigid-body model, or its gravity vector, the learner was
//! initialised with). A learner that knows nothing (`std = inf`) gives the prior's
//! command; a confident one (`std << s`) its own. Off (`None`, the default) is the
//! thesis' behaviour.
//!
//! What `std` is:
//!
//! * **SOGP / SPGP**: the square root of the latent predictive variance (3.2.4-3.2.5)
//!   in output units. The observation noise is left out on purpose: it is the same
//!   everywhere and says nothing about what the learner knows. With a prior mean (5.3)
//!   the GP predicts `m(x) + k^T alpha`, so far from the data both the mean and the
//!   blend tend to the prior: the blend then only matters where the GP has a little
//!   data (its mean is already moved, its variance still large) or when the prior mean
//!   and the controller's fallback differ. Without a prior mean (motor-babbling
//!   initialisation) the GP mean tends to 0 far from its data while its variance tends
//!   to `sigma_f^2`: there the blend hands over to the prior, which is the point.
//! * **LWPR**: the reference library's confidence bound `conf_j` (3.2.1; infinite where
//!   no trusted receptive field is active) widened by the largest activation:
//!   `std_j = conf_j / sqrt(max_w_j)` (infinite for `max_w_j = 0`). Inside a receptive
//!   field `max_w` is close to 1 and `std` is the bound; towards the edge of the data
//!   both grow, so the weight falls off smoothly before the prediction drops to 0. A
//!   young receptive field (before its cross-validation errors accumulate, about
//!   `0.1 / (1 - lambda)` updates) reports an optimistic bound. With a prior attached,
//!   predictions go through Algorithm 4 (thesis 5.2): where no field covers the query
//!   one is created from the prior's first-order expansion, trusted at once and with no
//!   error estimate yet, so its `std` is ~0 and the blend keeps the learner's output,
//!   which there *is* the prior's expansion. With an LWPR prior the blend therefore acts
//!   only where data-trained fields exist but predict badly (large cross-validated
//!   error), pulling the command toward the prior.
//!
//! Cost: one prediction of the prior per tick on top of the learner's (and for LWPR
//! with a prior, Algorithm 4 then the confidence pass), no allocation. Counted in
//! [`crate::Counters`]: `blended_ticks`, `blend_weight_sum` (mean weight) and
//! `prior_dominated_ticks` (some joint's weight < 0.5). A tick whose learned output is
//! unusable uses the fallback as before (counted in `fallbacks`, not blended); a tick
//! whose prior output is unusable keeps the learner's output unblended.

use serde::{Deserialize, Serialize};

use crate::error::{Result, invalid};

/// Settings of the confidence blend (see the module documentation).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Blend {
    /// Per joint, the learner uncertainty (standard deviation, output units: N m or V)
    /// at which learner and prior get equal weight; finite and > 0.
    pub scale: Vec<f64>,
}

impl Blend {
    /// Checks the settings for `n` joints (keys named as under `schedule.blend`).
    pub fn validate(&self, n: usize) -> Result<()> {
        if self.scale.len() != n {
            return Err(invalid(
                "schedule.blend.scale",
                format!("has {} values for {n} joints", self.scale.len()),
            ));
        }
        if let Some(i) = self.scale.iter().position(|s| !(s.is_finite() && *s > 0.0)) {
            return Err(invalid(
                format!("schedule.blend.scale[{i}]"),
                format!("must be finite and > 0, got {}", self.scale[i]),
            ));
        }
        Ok(())
    }

    /// The learner's weight `s^2 / (s^2 + std^2)` of joint `j` for uncertainty `std`, in
    /// `[0, 1]`: 0 for an infinite or NaN `std` (nothing known), 1 for `std = 0`.
    #[inline]
    pub fn weight(&self, j: usize, std: f64) -> f64 {
        if std.is_nan() || std < 0.0 {
            return 0.0;
        }
        let r = std / self.scale[j];
        // 1 / (1 + r^2) is 0 for r = inf and never exceeds 1.
        1.0 / (1.0 + r * r)
    }
}
