//! The one definition format of every experiment (`experiments/*.toml`); the reference
//! is `docs/experiments.md`.
//!
//! Every definition starts with the same header: `kind` (which runner: [`Kind`]),
//! `name` (the experiment, as `invdyn run NAME`), `table` (which of the kind's tables,
//! where it has several), `robot` (a shipped name or a robot file) and `quick_divisor`
//! (`--quick` shortens the run by this). Sections with the same name mean the same
//! thing in every kind: `[model]` (what the controllers know), `[plant]` (what the true
//! plant has that they do not), `[trajectory]`, `[gains]`, `[rates]`, `[durations]`,
//! `[lwpr]`, `[gp]`, `[babbling]`, `[blend]`, `[sensors]`. This module holds the header's
//! `kind` and the sections whose keys every kind shares.

use invdyn_sogp::GpConfig;
use serde::{Deserialize, Serialize};

use super::ExperimentError;
use super::hyper_init::HyperInit;

/// Which runner a definition selects.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Kind {
    /// Chapter 4 (Tables 4.1-4.4, section 4.3): PD, CT, ACT and LWPR on the PUMA 560.
    #[serde(rename = "ch4")]
    Ch4,
    /// Chapter 5 (Tables 5.1, 5.2): learners with priors on the asterisk.
    #[serde(rename = "ch5")]
    Ch5,
    /// Chapter 5's Figure 5.8: prediction time against training points.
    #[serde(rename = "prediction-time")]
    PredictionTime,
    /// Chapter 6 (Tables 6.1-6.7): the CRS A460 under voltage control.
    #[serde(rename = "ch6")]
    Ch6,
    /// The claims report over the other experiments.
    #[serde(rename = "claims")]
    Claims,
    /// A Monte Carlo sweep over a chapter-4 or chapter-6 experiment (`invdyn sweep`).
    #[serde(rename = "sweep")]
    Sweep,
}

impl Kind {
    /// Every kind, as written in a definition.
    pub const ALL: [(&'static str, Kind); 6] = [
        ("ch4", Kind::Ch4),
        ("ch5", Kind::Ch5),
        ("prediction-time", Kind::PredictionTime),
        ("ch6", Kind::Ch6),
        ("claims", Kind::Claims),
        ("sweep", Kind::Sweep),
    ];

    /// How a definition writes it.
    pub fn as_str(self) -> &'static str {
        Kind::ALL
            .iter()
            .find(|(_, k)| *k == self)
            .map_or("?", |(s, _)| s)
    }
}

/// The `kind` of a definition (TOML text): required, one of [`Kind::ALL`].
pub fn kind(text: &str) -> Result<Kind, ExperimentError> {
    let value: toml::Value =
        toml::from_str(text).map_err(|e| ExperimentError::Config(e.to_string()))?;
    let known = || {
        Kind::ALL
            .iter()
            .map(|(s, _)| *s)
            .collect::<Vec<_>>()
            .join(", ")
    };
    match value.get("kind") {
        None => Err(ExperimentError::Config(format!(
            "the definition has no top-level `kind` (one of: {})",
            known()
        ))),
        Some(k) => k
            .as_str()
            .and_then(|s| Kind::ALL.iter().find(|(n, _)| *n == s).map(|(_, k)| *k))
            .ok_or_else(|| ExperimentError::Config(format!("kind {k} is not one of: {}", known()))),
    }
}

/// `[gains]`: the error dynamics the feedback gains give (our choices: the thesis gives
/// none) and the command limit.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Gains {
    /// Natural frequency of the designed error dynamics, rad/s: computed-torque gains
    /// `omega^2, 2 zeta omega`; PD and feedforward gains the same times each joint's
    /// inertia `diag(M(q_0))` (and, under voltage control, divided by the motor's stall
    /// torque per volt).
    pub omega: f64,
    /// Damping ratio (default 1).
    #[serde(default = "one")]
    pub zeta: f64,
    /// Natural frequency of computed torque's error dynamics, rad/s (default `omega`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub ct_omega: Option<f64>,
    /// Saturation of every joint's command, N m (torque-controlled arms; a
    /// voltage-controlled arm saturates at its motors' rated voltage).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub limit: Option<f64>,
}

pub(crate) fn one() -> f64 {
    1.0
}

impl Gains {
    /// Checks the section (`limit` required when `needs_limit`).
    pub fn validate(&self, needs_limit: bool) -> Result<(), ExperimentError> {
        use super::limits::{bad, positive};
        positive("gains.omega", self.omega)?;
        positive("gains.zeta", self.zeta)?;
        if let Some(w) = self.ct_omega {
            positive("gains.ct_omega", w)?;
        }
        match self.limit {
            Some(l) => positive("gains.limit", l).map(drop),
            None if needs_limit => Err(bad("`gains.limit` is needed (N m)")),
            None => Ok(()),
        }
    }

    /// `ct_omega`, or `omega`.
    pub fn ct_omega(&self) -> f64 {
        self.ct_omega.unwrap_or(self.omega)
    }

    /// The command limit (validated present where needed).
    pub fn limit(&self) -> f64 {
        self.limit.unwrap_or(f64::INFINITY)
    }
}

/// `[rates]`: how often the learners learn.
#[derive(Debug, Clone, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Rates {
    /// LWPR training samples per second, Hz.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub lwpr_hz: Option<f64>,
    /// GP (SOGP, SPGP) training samples per second, Hz.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub gp_hz: Option<f64>,
    /// GP hyperparameter steps per second, Hz (absent: one step every tick).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub hyper_hz: Option<f64>,
}

impl Rates {
    /// The rate `key` (`lwpr_hz`, `gp_hz` or `hyper_hz`), required and in
    /// `(0, MAX_RATE_HZ]`.
    pub fn get(&self, key: &str) -> Result<f64, ExperimentError> {
        let v = match key {
            "lwpr_hz" => self.lwpr_hz,
            "gp_hz" => self.gp_hz,
            _ => self.hyper_hz,
        };
        let v = v.ok_or_else(|| super::limits::bad(format!("`rates.{key}` is needed (Hz)")))?;
        super::limits::rate(&format!("rates.{key}"), v)
    }
}

/// `[model]`: what the controllers know.
#[derive(Debug, Clone, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ModelSection {
    /// Relative error of the controllers' model (which parameters: see the kind).
    #[serde(default)]
    pub error: f64,
    /// The learners' prior: `full` (the rigid-body model), `gravity` (its gravity vector)
    /// or `none` (where the kind lets it be chosen).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub prior: Option<String>,
}

impl ModelSection {
    /// Checks `error` (finite, above -1).
    pub fn validate(&self) -> Result<(), ExperimentError> {
        if !(self.error.is_finite() && self.error > -1.0) {
            return Err(super::limits::bad(format!(
                "`model.error` must be finite and above -1, got {}",
                self.error
            )));
        }
        Ok(())
    }
}

/// `[gp]`: the settings of the GP learners, `invdyn_sogp::GpConfig`'s keys (e.g.
/// `capacity`, `hyper_trust`, `learn_step_flops`), plus `hyper_init` (how their initial
/// hyperparameters are chosen: `data` or `babbling`).
pub fn gp_section(v: Option<&toml::Value>) -> Result<(GpConfig, HyperInit), ExperimentError> {
    let Some(v) = v else {
        return Ok((GpConfig::default(), HyperInit::default()));
    };
    let mut table = v
        .as_table()
        .cloned()
        .ok_or_else(|| super::limits::bad("`gp` must be a table"))?;
    let hyper_init = match table.remove("hyper_init") {
        Some(h) => HyperInit::deserialize(h).map_err(|e| {
            super::limits::bad(format!("`gp.hyper_init`: {e} (`data` or `babbling`)"))
        })?,
        None => HyperInit::default(),
    };
    let text = toml::to_string(&table).map_err(|e| ExperimentError::Config(e.to_string()))?;
    let gp =
        GpConfig::from_toml_str(&text).map_err(|e| ExperimentError::Config(format!("gp: {e}")))?;
    Ok((gp, hyper_init))
}

/// `[trajectory]` of kind `asterisk` (5.3.1): strokes out and back along 8 rays in the
/// plane of the tool's x and y axes, about the tool position of `centre_q`, orientation
/// held.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AsteriskSection {
    /// Always `asterisk`.
    pub kind: String,
    /// The configuration whose tool position is the centre, rad.
    pub centre_q: Vec<f64>,
    /// Ray length, m.
    pub radius: f64,
    /// Time of one stroke (out or back), s.
    pub stroke_time: f64,
}

impl AsteriskSection {
    /// Checks the section against an `n`-joint robot; returns the ticks of one cycle
    /// (16 strokes).
    pub fn validate(&self, n: usize, robot: &str) -> Result<u64, ExperimentError> {
        use super::limits::{all_finite, bad, positive};
        if self.kind != "asterisk" {
            return Err(bad(format!(
                "`trajectory.kind` is `{}`; this experiment runs on `asterisk`",
                self.kind
            )));
        }
        if self.centre_q.len() != n {
            return Err(bad(format!(
                "`trajectory.centre_q` has {} values, {robot} has {n} joints",
                self.centre_q.len()
            )));
        }
        all_finite("trajectory.centre_q", &self.centre_q)?;
        positive("trajectory.radius", self.radius)?;
        positive("trajectory.stroke_time", self.stroke_time)?;
        super::limits::trajectory("trajectory.stroke_time", 16.0 * self.stroke_time)
    }

    /// One cycle of the asterisk on `model`, tabulated at the control period.
    pub fn tabulate(
        &self,
        model: &invdyn_dynamics::Model,
    ) -> Result<invdyn_sim::trajectory::JointTrajectory, ExperimentError> {
        use invdyn_sim::trajectory::{Asterisk, IkConversion, to_joint_space};
        let mut ws = invdyn_dynamics::Workspace::new(model);
        let centre = invdyn_dynamics::forward_kinematics(model, &mut ws, &self.centre_q)
            .map_err(ExperimentError::dynamics)?;
        let star = Asterisk {
            centre: centre.translation.vector,
            radius: self.radius,
            stroke_time: self.stroke_time,
            first_direction: 0.0,
            orientation: Some(centre.rotation),
        };
        to_joint_space(model, &star, &self.centre_q, &IkConversion::default())
            .map_err(ExperimentError::sim)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn kind_is_required_and_named() {
        assert_eq!(kind("kind = \"ch4\"").unwrap(), Kind::Ch4);
        assert_eq!(
            kind("kind = \"prediction-time\"").unwrap(),
            Kind::PredictionTime
        );
        let e = kind("name = \"x\"").unwrap_err().to_string();
        assert!(
            e.contains("no top-level `kind`") && e.contains("ch6"),
            "{e}"
        );
        let e = kind("kind = \"ch7\"").unwrap_err().to_string();
        assert!(e.contains("ch7") && e.contains("claims"), "{e}");
        let e = kind("kind = 4").unwrap_err().to_string();
        assert!(e.contains("not one of"), "{e}");
    }

    #[test]
    fn gp_section_takes_hyper_init_and_gp_keys() {
        let v: toml::Value =
            toml::from_str("capacity = 20\nhyper_init = \"babbling\"\nhyper_trust = 1.0").unwrap();
        let (gp, h) = gp_section(Some(&v)).unwrap();
        assert_eq!(gp.capacity, Some(20));
        assert_eq!(gp.hyper_trust, Some(1.0));
        assert_eq!(h, HyperInit::Babbling);
        let v: toml::Value = toml::from_str("capacity = 20\nbogus = 1").unwrap();
        assert!(
            gp_section(Some(&v))
                .unwrap_err()
                .to_string()
                .contains("bogus")
        );
        let v: toml::Value = toml::from_str("hyper_init = \"offline\"").unwrap();
        assert!(
            gp_section(Some(&v))
                .unwrap_err()
                .to_string()
                .contains("hyper_init")
        );
    }

    #[test]
    fn gains_need_a_limit_where_the_kind_does() {
        let g = Gains {
            omega: 10.0,
            zeta: 1.0,
            ct_omega: None,
            limit: None,
        };
        assert!(g.validate(false).is_ok());
        assert!(
            g.validate(true)
                .unwrap_err()
                .to_string()
                .contains("gains.limit")
        );
        assert_eq!(g.ct_omega(), 10.0);
    }
}
