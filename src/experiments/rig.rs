//! The rig a plan runs on: the true plant under each condition, what the controllers
//! know, the trajectories, and the settings every run of an experiment shares (gains,
//! limits, sensors, clock, offline data). [`Rig::controller`] builds the controller a
//! [`ControllerSpec`] describes, the same way for every chapter.

use std::sync::Arc;

use invdyn_controller::{
    Adaptive, AdaptiveConfig, Controller, ControllerConfig, CostClock, Costs, Gains, InverseModel,
    Law as CtlLaw, LwprModel, Output, RbdModel, RbdPrior, Schedule, SogpModel, SpgpModel,
    TrainingAcceleration, gp_prior, lwpr_prior,
};
use invdyn_dynamics::Model;
use invdyn_lwpr::Lwpr;
use invdyn_sim::trajectory::JointTrajectory;
use invdyn_sim::{PlantConfig, SensorConfig};
use invdyn_sogp::{Sogp, Spgp};
use nalgebra::{DMatrix, Vector3};

use super::ExperimentError;
use super::limits::DT;
use super::plan::{ControllerSpec, Init, Law, Learned, Learner, Prior};
use super::progress::Progress;
use super::run_log::LogSettings;

/// Training samples `(x, y)`: rows `[q, qd, qdd_d]` and the applied commands.
pub type Samples = (Vec<Vec<f64>>, Vec<Vec<f64>>);

/// What every run of an experiment shares.
#[derive(Clone)]
pub struct Rig {
    /// The true plant of every condition (index 0: the default).
    pub plants: Vec<Model>,
    /// Plant settings (integration, actuation, Coulomb model); `dt` is [`DT`].
    pub plant_config: PlantConfig,
    /// Sensor settings; each run seeds them with its own seed.
    pub sensors: SensorConfig,
    /// What the model-based controllers and priors know.
    pub model: Model,
    /// What the controllers' models output (torques or motor voltages).
    pub output: Output,
    /// Feedback gains of PD, feedforward and learned feedforward (torque or voltage
    /// gains), also the feedback-only fallback of every law.
    pub gains: Gains,
    /// Acceleration gains of computed torque and adaptive computed torque.
    pub gains_ct: Gains,
    /// Saturation of the command per joint.
    pub limits: Vec<f64>,
    /// The deterministic cost clock of every controller.
    pub costs: Costs,
    /// Which acceleration training samples carry.
    pub acceleration: TrainingAcceleration,
    /// Adaptive computed torque settings (the friction model is the law's).
    pub adaptive: AdaptiveConfig,
    /// The trajectories phases follow.
    pub trajectories: Vec<JointTrajectory>,
    /// Desired tool positions of every sample of each trajectory, where the per-cycle
    /// task errors are measured (`None`: not measured).
    pub tool_paths: Vec<Option<Vec<Vector3<f64>>>>,
    /// Where payloads sit, in the tool frame, m.
    pub payload_site: Vector3<f64>,
    /// Motor-babbling data of [`Init::Babbling`].
    pub babbling: Option<Arc<Samples>>,
    /// A GP trained on babbling data takes every this-many-th point.
    pub gp_babbling_every: usize,
    /// The batch of [`Init::Hyperparameters`]: inputs and targets.
    pub hyper_batch: Option<Arc<(DMatrix<f64>, DMatrix<f64>)>>,
    /// `--quick` divisor of [`super::plan::Length::Seconds`] (1: full length).
    pub scale: f64,
    /// The progress display every run advances.
    pub(crate) progress: Progress,
    /// What runs keep for the MCAP log (`None`: nothing).
    pub log: Option<LogSettings>,
}

fn control(e: invdyn_controller::ControlError) -> ExperimentError {
    ExperimentError::control(e)
}

impl Rig {
    /// The model of a prior.
    pub fn prior_model(&self, prior: Prior) -> Model {
        match prior {
            Prior::Rbd => self.model.clone(),
            Prior::Gravity => self.model.gravity_only(),
        }
    }

    fn rbd(&self, prior: Prior) -> Result<RbdModel, ExperimentError> {
        RbdModel::new(self.prior_model(prior), self.output).map_err(control)
    }

    /// The learner of `spec`, with its prior and offline initialisation.
    pub fn learner(&self, spec: &Learned) -> Result<Box<dyn InverseModel>, ExperimentError> {
        let n = self.model.dof();
        let prior = match spec.prior {
            Some(p) => Some(RbdPrior::new(self.prior_model(p), self.output).map_err(control)?),
            None => None,
        };
        let babbling = match spec.init {
            Init::Babbling => Some(self.babbling.clone().ok_or_else(|| {
                ExperimentError::Config("babbling initialisation without babbling data".into())
            })?),
            _ => None,
        };
        let batch = match spec.init {
            Init::Hyperparameters => Some(self.hyper_batch.clone().ok_or_else(|| {
                ExperimentError::Config(
                    "hyperparameter initialisation without a babbling batch".into(),
                )
            })?),
            _ => None,
        };
        Ok(match &spec.learner {
            Learner::Lwpr(cfg) => {
                let mut l = Lwpr::new(cfg.clone(), 3 * n, n).map_err(ExperimentError::learner)?;
                if let Some(p) = &prior {
                    l.set_shared_prior(lwpr_prior(p));
                }
                if let Some(d) = babbling {
                    for (x, y) in d.0.iter().zip(&d.1) {
                        l.update(x, y).map_err(ExperimentError::learner)?;
                    }
                }
                Box::new(LwprModel::new(l))
            }
            Learner::Sogp(cfg) => {
                let mut s = Sogp::new(cfg.clone(), 3 * n, n).map_err(ExperimentError::learner)?;
                if let Some(p) = &prior {
                    s.set_prior(Some(gp_prior(p)));
                }
                if let Some(b) = &batch {
                    s.initialise_hyperparameters(&b.0, &b.1)
                        .map_err(ExperimentError::learner)?;
                }
                if let Some(d) = babbling {
                    let (x, y) = self.babbling_rows(&d);
                    s.fit(&x, &y).map_err(ExperimentError::learner)?;
                }
                Box::new(SogpModel::new(s))
            }
            Learner::Spgp(cfg) => {
                let mut s = Spgp::new(cfg.clone(), 3 * n, n).map_err(ExperimentError::learner)?;
                if let Some(p) = &prior {
                    s.set_prior(Some(gp_prior(p)));
                }
                if let Some(b) = &batch {
                    s.initialise_hyperparameters(&b.0, &b.1)
                        .map_err(ExperimentError::learner)?;
                }
                if let Some(d) = babbling {
                    let (x, y) = self.babbling_rows(&d);
                    s.fit(&x, &y).map_err(ExperimentError::learner)?;
                }
                Box::new(SpgpModel::new(s))
            }
        })
    }

    /// Every [`Rig::gp_babbling_every`]-th babbling sample as matrices.
    fn babbling_rows(&self, d: &Samples) -> (DMatrix<f64>, DMatrix<f64>) {
        let n = self.model.dof();
        let rows: Vec<usize> = (0..d.0.len())
            .step_by(self.gp_babbling_every.max(1))
            .collect();
        let x = DMatrix::from_fn(rows.len(), 3 * n, |r, c| d.0[rows[r]][c]);
        let y = DMatrix::from_fn(rows.len(), n, |r, c| d.1[rows[r]][c]);
        (x, y)
    }

    /// The controller `spec` describes, on the rig's clock, learning on.
    pub fn controller(&self, spec: &ControllerSpec) -> Result<Controller, ExperimentError> {
        let (law, gains, update_hz, background_hz) = match &spec.law {
            Law::Pd => (CtlLaw::Pd, &self.gains, None, None),
            Law::Feedforward => (
                CtlLaw::Feedforward(Box::new(self.rbd(Prior::Rbd)?)),
                &self.gains,
                None,
                None,
            ),
            Law::ComputedTorque => (
                CtlLaw::ComputedTorque(Box::new(self.rbd(Prior::Rbd)?)),
                &self.gains_ct,
                None,
                None,
            ),
            Law::Adaptive(friction) => {
                let cfg = AdaptiveConfig {
                    friction: *friction,
                    ..self.adaptive.clone()
                };
                let a = Adaptive::new(self.model.clone(), cfg).map_err(control)?;
                (CtlLaw::Adaptive(Box::new(a)), &self.gains_ct, None, None)
            }
            Law::Learned(l) => (
                CtlLaw::Feedforward(self.learner(l)?),
                &self.gains,
                Some(l.update_hz),
                l.background_hz,
            ),
        };
        let fallback: Option<Box<dyn InverseModel>> = match spec.fallback {
            Some(p) => Some(Box::new(self.rbd(p)?)),
            None => None,
        };
        let config = ControllerConfig {
            period_s: DT,
            gains: gains.clone(),
            fallback_gains: Some(self.gains.clone()),
            limits: self.limits.clone(),
            max_model_output: None,
            schedule: Schedule {
                update_hz,
                background_hz,
                acceleration: self.acceleration,
                envelope: Some(super::setup::training_envelope(&self.model)),
                blend: spec.blend.clone(),
                ..Schedule::default()
            },
        };
        Controller::new(config, law, fallback, Box::new(CostClock::new(self.costs)))
            .map_err(control)
    }
}
