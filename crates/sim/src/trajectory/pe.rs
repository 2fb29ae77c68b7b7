//! The persistently exciting joint trajectory of thesis eq. (4.2).
//!
//! As printed, `q_i = a_i + b_i sum_{l=1}^{3} (sin(w t) + cos(2 w t))`: the summand does
//! not depend on `l`, so the sum is `3 (sin(w t) + cos(2 w t))`. That is
//! [`PeForm::AsPrinted`], the default. Because two frequencies excite few parameters,
//! [`PeForm::Harmonics`] offers the reading with the index in the frequencies,
//! `sum_l (sin(l w t) + cos(2 l w t))`, for users who want richer excitation.

use serde::{Deserialize, Serialize};

use super::JointTrajectory;
use invdyn_dynamics::MAX_DOF;

use super::sample_count;
use crate::error::{Result, check_dt, invalid, positive};
use crate::limits::MAX_PE_TERMS;

/// Which reading of (4.2).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", tag = "form")]
pub enum PeForm {
    /// `3 (sin(w t) + cos(2 w t))`, eq. (4.2) literally.
    #[default]
    AsPrinted,
    /// `sum_{l=1}^{terms} (sin(l w t) + cos(2 l w t))`.
    Harmonics {
        /// Number of terms.
        terms: u32,
    },
}

/// Eq. (4.2) with per-joint offsets `a_i` and gains `b_i`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PersistentExcitation {
    /// Offsets `a_i`, rad.
    pub a: Vec<f64>,
    /// Gains `b_i`, rad.
    pub b: Vec<f64>,
    /// Fundamental angular frequency `w_PE`, rad/s.
    pub w: f64,
    /// Reading of the sum.
    #[serde(default)]
    pub form: PeForm,
}

impl PersistentExcitation {
    /// Validates the settings.
    pub fn validate(&self) -> Result<()> {
        if self.a.len() != self.b.len() || self.a.is_empty() {
            return Err(invalid("pe", "a and b need the same, non-zero length"));
        }
        if self.a.iter().chain(&self.b).any(|v| !v.is_finite()) {
            return Err(invalid("pe", "a and b must be finite"));
        }
        if self.a.len() > MAX_DOF {
            return Err(invalid(
                "pe",
                format!("has {} joints; at most {MAX_DOF} (MAX_DOF)", self.a.len()),
            ));
        }
        positive("pe.w", self.w)?;
        if let PeForm::Harmonics { terms } = self.form
            && !(1..=MAX_PE_TERMS).contains(&terms)
        {
            return Err(invalid(
                "pe.form.terms",
                format!("must be in 1..={MAX_PE_TERMS} (MAX_PE_TERMS), got {terms}"),
            ));
        }
        Ok(())
    }

    /// The common waveform `s(t)` and its two time derivatives.
    pub fn waveform(&self, t: f64) -> (f64, f64, f64) {
        let w = self.w;
        let term = |k: f64| {
            let (s1, c1) = (k * w * t).sin_cos();
            let (s2, c2) = (2.0 * k * w * t).sin_cos();
            (
                s1 + c2,
                k * w * c1 - 2.0 * k * w * s2,
                -(k * w).powi(2) * s1 - (2.0 * k * w).powi(2) * c2,
            )
        };
        match self.form {
            PeForm::AsPrinted => {
                let (a, b, c) = term(1.0);
                (3.0 * a, 3.0 * b, 3.0 * c)
            }
            PeForm::Harmonics { terms } => (1..=terms).fold((0.0, 0.0, 0.0), |acc, l| {
                let (a, b, c) = term(l as f64);
                (acc.0 + a, acc.1 + b, acc.2 + c)
            }),
        }
    }

    /// Period `2 pi / w`.
    pub fn period(&self) -> f64 {
        2.0 * std::f64::consts::PI / self.w
    }

    /// Tabulates the trajectory over `duration` seconds at period `dt` (analytic
    /// derivatives). `duration / dt` samples must fit
    /// [`crate::limits::MAX_TRAJECTORY_VALUES`], checked before anything is allocated.
    pub fn tabulate(&self, dt: f64, duration: f64) -> Result<JointTrajectory> {
        self.validate()?;
        check_dt("dt", dt)?;
        positive("duration", duration)?;
        let len = sample_count("duration", duration, dt, self.a.len(), 0)?;
        let periodic = (self.period() - len as f64 * dt).abs() < 1e-9;
        JointTrajectory::tabulate(self.a.len(), dt, len, periodic, |t, q, qd, qdd| {
            let (s, sd, sdd) = self.waveform(t);
            for i in 0..q.len() {
                q[i] = self.a[i] + self.b[i] * s;
                qd[i] = self.b[i] * sd;
                qdd[i] = self.b[i] * sdd;
            }
        })
    }
}
