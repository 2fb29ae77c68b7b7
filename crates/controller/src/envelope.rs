//! The physical envelope of training samples: what a learner inside the loop may learn.
//!
//! A learned controller trains on `([q, qd, qdd], u)` samples from the sensors and its own
//! command. A glitch (an encoder jump, a filter transient, a collision) produces a sample
//! no arm can produce, and one such sample can bend a learner's local models for good.
//! The controller therefore enqueues only samples inside an [`Envelope`]: per joint, the
//! position range, the largest speed and acceleration, and the largest command (torque or
//! motor voltage). Samples outside it are counted (`Counters::outside_envelope`) and not
//! learned. A sample with a non-finite value is never learned, envelope or not.

use invdyn_dynamics::Model;
use serde::{Deserialize, Serialize};

use crate::error::{Result, invalid};

/// Per-joint bounds a training sample must satisfy to be learned.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Envelope {
    /// Position range `[lo, hi]` per joint, rad (or m); `None`: any position.
    #[serde(default)]
    pub q: Option<Vec<[f64; 2]>>,
    /// Largest `|qd|` per joint, rad/s.
    pub qd_max: Vec<f64>,
    /// Largest `|qdd|` per joint, rad/s^2.
    pub qdd_max: Vec<f64>,
    /// Largest `|u|` per joint (N m or V); `None`: the controller's command limits.
    #[serde(default)]
    pub u_max: Option<Vec<f64>>,
}

impl Envelope {
    /// The envelope of `model`: its joint limits (widened by `margin` rad on each side),
    /// its velocity limits where the model has them (else `qd_default`), `qdd_max` on
    /// every joint, and the controller's command limits.
    pub fn from_model(model: &Model, margin: f64, qd_default: f64, qdd_max: f64) -> Self {
        let q = model
            .limits()
            .map(|l| match l {
                Some([lo, hi]) => [lo - margin, hi + margin],
                None => [f64::NEG_INFINITY, f64::INFINITY],
            })
            .collect();
        let qd_max = model
            .joints()
            .iter()
            .map(|j| j.velocity_limit.unwrap_or(qd_default))
            .collect();
        Self {
            q: Some(q),
            qd_max,
            qdd_max: vec![qdd_max; model.dof()],
            u_max: None,
        }
    }

    /// Checks the envelope for an `n`-joint controller: lengths, and bounds that are
    /// positive (infinite allowed) and ordered.
    pub(crate) fn validate(&self, n: usize) -> Result<()> {
        let len = |name: &str, len: usize| -> Result<()> {
            if len != n {
                return Err(invalid(
                    format!("schedule.envelope.{name}"),
                    format!("has {len} values for {n} joints"),
                ));
            }
            Ok(())
        };
        let positive = |name: &str, v: &[f64]| -> Result<()> {
            len(name, v.len())?;
            if let Some(i) = v.iter().position(|x| x.is_nan() || *x <= 0.0) {
                return Err(invalid(
                    format!("schedule.envelope.{name}[{i}]"),
                    format!("is {}; must be > 0 (inf allowed)", v[i]),
                ));
            }
            Ok(())
        };
        positive("qd_max", &self.qd_max)?;
        positive("qdd_max", &self.qdd_max)?;
        if let Some(u) = &self.u_max {
            positive("u_max", u)?;
        }
        if let Some(q) = &self.q {
            len("q", q.len())?;
            if let Some(i) = q
                .iter()
                .position(|[lo, hi]| lo.is_nan() || hi.is_nan() || lo >= hi)
            {
                return Err(invalid(
                    format!("schedule.envelope.q[{i}]"),
                    format!("is {:?}; must be [lo, hi] with lo < hi", q[i]),
                ));
            }
        }
        Ok(())
    }

    /// Whether the sample `x = [q, qd, qdd]`, `u` lies inside, with `limits` the
    /// controller's command limits (used when `u_max` is `None`). Never allocates.
    pub(crate) fn contains(&self, x: &[f64], u: &[f64], limits: &[f64]) -> bool {
        let n = u.len();
        let (q, rest) = x.split_at(n);
        let (qd, qdd) = rest.split_at(n);
        let u_max = self.u_max.as_deref().unwrap_or(limits);
        for i in 0..n {
            if let Some(range) = &self.q
                && !(q[i] >= range[i][0] && q[i] <= range[i][1])
            {
                return false;
            }
            if !(qd[i].abs() <= self.qd_max[i]
                && qdd[i].abs() <= self.qdd_max[i]
                && u[i].abs() <= u_max[i])
            {
                return false;
            }
        }
        true
    }
}
