//! Adaptive computed torque (Craig, Hsu and Sastry; thesis 3.1.2, eq. 3.2).
//!
//! The control is computed torque (2.41) with the current estimate `theta_hat` of the
//! linear parameters (2.24): `u = M_hat(q) qdd_r + C_hat qd + G_hat + F_hat(qd)`,
//! `qdd_r = qdd_d + K_d e' + K_p e`. Every `update_every` ticks the estimate follows the
//! gradient law (3.2)
//!
//! ```text
//! theta_hat' = gamma Y(q, qd, qdd)^T M_hat(q)^-1 E,     E = e' + psi e
//! ```
//!
//! with the measured (filtered) acceleration in the regressor `Y` and `E` the filtered
//! servo error. The step is integrated over the update interval, then projected into
//! per-parameter bounds (the a-priori bounds Craig et al. need so that `M_hat^-1` stays
//! bounded), and refused if the projected estimate is not physically valid (counted).
//! Which drive terms the adaptive model contains is a choice ([`AdaptiveFriction`]):
//! the thesis' Simulation IV compares the full friction model with "only partial
//! knowledge ... (in this case only viscous friction)" (4.4), [`AdaptiveFriction::ViscousOnly`].

use invdyn_dynamics::regressor::{
    DRIVE_PARAMS_PER_JOINT, PARAMS_PER_LINK, drive_parameters_valid, link_parameters_valid,
    n_parameters, parameters, regressor,
};
use invdyn_dynamics::{Model, Workspace, inverse_dynamics, solve_mass};
use nalgebra::DMatrix;
use serde::{Deserialize, Serialize};

use crate::error::{Result, invalid};

/// Which friction terms the adaptive model contains.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum AdaptiveFriction {
    /// Viscous and Coulomb friction, both adapted.
    #[default]
    Full,
    /// Viscous friction only (adapted); Coulomb friction absent from the model: the
    /// thesis' "partial knowledge" of Simulation IV (4.4).
    ViscousOnly,
    /// Coulomb friction only (adapted); viscous friction absent from the model.
    CoulombOnly,
    /// No friction in the model.
    None,
}

/// Settings of the adaptive law.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct AdaptiveConfig {
    /// Adaptive gain `gamma` (the thesis uses 0.01).
    pub gamma: f64,
    /// Filtered-error weight `psi` in `E = e' + psi e`, 1/s.
    pub psi: f64,
    /// Ticks between parameter updates (5 at 1 kHz: the thesis' 5 ms).
    pub update_every: u32,
    /// Friction terms of the adaptive model.
    pub friction: AdaptiveFriction,
    /// Whether the motor armature is adapted (else fixed at its initial value).
    pub adapt_armature: bool,
    /// Bounds: each parameter stays within `theta_0 +- (bound_fraction |theta_0| +
    /// bound_floor)`.
    pub bound_fraction: f64,
    /// Absolute part of the bounds.
    pub bound_floor: f64,
}

impl Default for AdaptiveConfig {
    fn default() -> Self {
        Self {
            gamma: 0.01,
            psi: 10.0,
            update_every: 5,
            friction: AdaptiveFriction::Full,
            adapt_armature: true,
            bound_fraction: 1.0,
            bound_floor: 0.05,
        }
    }
}

/// The adaptive law's state: the estimated model and its parameters.
#[derive(Debug, Clone)]
pub struct Adaptive {
    config: AdaptiveConfig,
    estimate: Model,
    ws: Workspace,
    theta: Vec<f64>,
    lower: Vec<f64>,
    upper: Vec<f64>,
    adapted: Vec<bool>,
    y: DMatrix<f64>,
    scratch: Vec<f64>,
    trial: Vec<f64>,
    ticks: u64,
    rejected: u64,
}

impl Adaptive {
    /// Starts from the initial (possibly wrong) model `initial`.
    pub fn new(initial: Model, config: AdaptiveConfig) -> Result<Self> {
        for (name, v) in [
            ("gamma", config.gamma),
            ("psi", config.psi),
            ("bound_fraction", config.bound_fraction),
            ("bound_floor", config.bound_floor),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(invalid(
                    format!("adaptive.{name}"),
                    "must be finite and >= 0",
                ));
            }
        }
        if config.update_every == 0 {
            return Err(invalid("adaptive.update_every", "must be >= 1"));
        }
        let mut estimate = match config.friction {
            AdaptiveFriction::Full => initial,
            AdaptiveFriction::ViscousOnly => {
                let mut spec = initial.into_spec();
                for j in &mut spec.joints {
                    j.drive.coulomb = [0.0, 0.0];
                }
                Model::from_spec(spec)?
            }
            AdaptiveFriction::CoulombOnly => {
                let mut spec = initial.into_spec();
                for j in &mut spec.joints {
                    j.drive.viscous = 0.0;
                }
                Model::from_spec(spec)?
            }
            AdaptiveFriction::None => initial.without_friction(),
        };
        let n = estimate.dof();
        let p = n_parameters(&estimate);
        let mut theta = vec![0.0; p];
        parameters(&estimate, &mut theta)?;
        let mut adapted = vec![true; p];
        for j in 0..n {
            let d = PARAMS_PER_LINK * n + DRIVE_PARAMS_PER_JOINT * j;
            adapted[d] = config.adapt_armature;
            let (visc, coul) = match config.friction {
                AdaptiveFriction::Full => (true, true),
                AdaptiveFriction::ViscousOnly => (true, false),
                AdaptiveFriction::CoulombOnly => (false, true),
                AdaptiveFriction::None => (false, false),
            };
            adapted[d + 1] = visc;
            adapted[d + 2] = coul;
            adapted[d + 3] = coul;
        }
        let half = |t: f64| config.bound_fraction * t.abs() + config.bound_floor;
        let mut lower: Vec<f64> = theta.iter().map(|t| t - half(*t)).collect();
        let mut upper: Vec<f64> = theta.iter().map(|t| t + half(*t)).collect();
        // Sign constraints the physics imposes: masses, armatures, viscous and Tc+ >= 0,
        // Tc- <= 0.
        for j in 0..n {
            lower[PARAMS_PER_LINK * j] = lower[PARAMS_PER_LINK * j].max(0.0);
            let d = PARAMS_PER_LINK * n + DRIVE_PARAMS_PER_JOINT * j;
            for k in d..d + 3 {
                lower[k] = lower[k].max(0.0);
            }
            upper[d + 3] = upper[d + 3].min(0.0);
        }
        // Make sure the model is the one the parameters describe.
        if !estimate.try_set_parameters(&theta) {
            return Err(invalid(
                "adaptive",
                "the initial model's parameters are not physically valid",
            ));
        }
        let ws = Workspace::new(&estimate);
        Ok(Self {
            config,
            ws,
            y: DMatrix::zeros(n, p),
            scratch: vec![0.0; n],
            trial: theta.clone(),
            lower,
            upper,
            adapted,
            theta,
            estimate,
            ticks: 0,
            rejected: 0,
        })
    }

    /// The current parameter estimate (layout of `regressor::parameters`).
    pub fn theta(&self) -> &[f64] {
        &self.theta
    }

    /// The current estimated model.
    pub fn estimate(&self) -> &Model {
        &self.estimate
    }

    /// Link or drive blocks whose update was refused because the projected estimate was
    /// not physically valid.
    pub fn rejected(&self) -> u64 {
        self.rejected
    }

    /// Computed torque with the current estimate: `u = ID_hat(q, qd, qdd_r)`.
    pub(crate) fn control(
        &mut self,
        q: &[f64],
        qd: &[f64],
        qdd_r: &[f64],
        u: &mut [f64],
    ) -> Result<()> {
        inverse_dynamics(&self.estimate, &mut self.ws, q, qd, qdd_r, u)?;
        Ok(())
    }

    /// One tick of the adaptation: every `update_every` ticks, integrates (3.2) over the
    /// interval `update_every * dt`. Returns whether an update was attempted.
    pub(crate) fn adapt(
        &mut self,
        dt: f64,
        q: &[f64],
        qd: &[f64],
        qdd: &[f64],
        e: &[f64],
        ed: &[f64],
    ) -> Result<bool> {
        self.ticks += 1;
        if !self.ticks.is_multiple_of(self.config.update_every as u64) {
            return Ok(false);
        }
        let n = self.estimate.dof();
        // v = M_hat^-1 E
        for i in 0..n {
            self.scratch[i] = ed[i] + self.config.psi * e[i];
        }
        solve_mass(&self.estimate, &mut self.ws, q, &mut self.scratch, true)?;
        regressor(&self.estimate, &mut self.ws, q, qd, qdd, &mut self.y)?;
        let h = dt * self.config.update_every as f64 * self.config.gamma;
        for k in 0..self.theta.len() {
            let mut step = 0.0;
            if self.adapted[k] {
                for i in 0..n {
                    step += self.y[(i, k)] * self.scratch[i];
                }
            }
            self.trial[k] = (self.theta[k] + h * step).clamp(self.lower[k], self.upper[k]);
        }
        // Link by link: a block whose step leaves the physically valid set keeps its
        // previous value (Puma link 1, massless with a singular inertia, sits on the
        // boundary of that set; one such link must not freeze the whole estimate).
        for j in 0..n {
            let r = PARAMS_PER_LINK * j..PARAMS_PER_LINK * (j + 1);
            if !link_parameters_valid(&self.trial[r.clone()]) {
                self.trial[r.clone()].copy_from_slice(&self.theta[r]);
                self.rejected += 1;
            }
            let d = PARAMS_PER_LINK * n + DRIVE_PARAMS_PER_JOINT * j;
            let r = d..d + DRIVE_PARAMS_PER_JOINT;
            if !drive_parameters_valid(&self.trial[r.clone()]) {
                self.trial[r.clone()].copy_from_slice(&self.theta[r]);
                self.rejected += 1;
            }
        }
        if self.estimate.try_set_parameters(&self.trial) {
            self.theta.copy_from_slice(&self.trial);
        } else {
            self.rejected += 1;
        }
        Ok(true)
    }
}
