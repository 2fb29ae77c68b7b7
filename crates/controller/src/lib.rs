//! # invdyn-controller
//!
//! The control laws of thesis chapters 2-3 and the learning controllers of chapters 4-6:
//! independent-joint PD (2.30), nonlinear feedforward (2.37-2.39), computed torque
//! (2.41-2.42), adaptive computed torque (3.2), and learned control `u = u_FB + f(x)` in
//! feedforward or computed-torque form, where `f` is any [`InverseModel`]: the analytic
//! rigid-body model (exact, perturbed or gravity only), LWPR, SOGP or SPGP. Commands are
//! torques, or motor voltages for motor-driven arms.
//!
//! Every tick runs the control law first, then fits learner updates and hyperparameter
//! steps into what is left of the tick's budget (multi-rate, bounded steps, deferred or
//! dropped by policy and counted: samples learned / deferred / dropped, background
//! steps run / deferred / dropped), timed by a [`Clock`]: the wall clock, or a
//! deterministic cost model for reproducible experiments. A tick never allocates.
//!
//! Optionally ([`Blend`], off by default as in the thesis) the learned output is blended
//! with the prior by the learner's own uncertainty, so that where the learner knows
//! nothing the prior takes over instead of a ~0 prediction (see [`blend`]).
//!
//! The controller knows nothing of the simulator: it sees references and measurements.
//!
//! ```
//! use invdyn_controller::*;
//! use invdyn_dynamics::Model;
//!
//! let model = Model::load("puma560")?;
//! let config = ControllerConfig {
//!     period_s: 1e-3,
//!     gains: Gains::from_natural_frequency(6, 20.0, 1.0),   // acceleration gains
//!     fallback_gains: None,
//!     limits: vec![200.0; 6],
//!     max_model_output: None,
//!     schedule: Schedule::default(),
//! };
//! let law = Law::ComputedTorque(Box::new(RbdModel::new(model, Output::Torque)?));
//! let mut ctl = Controller::new(config, law, None, Box::new(WallClock::default()))?;
//! let (q, zero) = ([0.1; 6], [0.0; 6]);
//! let mut tau = [0.0; 6];
//! ctl.tick(Reference { q: &q, qd: &zero, qdd: &zero }, Measured { q: &q, qd: &zero, qdd: &zero }, &mut tau)?;
//! assert!(tau[1] > 10.0); // holds the arm against gravity
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```
#![forbid(unsafe_code)]
#![warn(missing_docs)]
#![allow(clippy::needless_range_loop)]

pub mod adaptive;
pub mod blend;
pub mod clock;
pub mod controller;
pub mod envelope;
pub mod error;
pub mod gains;
pub mod inverse_model;
pub mod learners;
pub mod queue;
pub mod stats;

pub use adaptive::{Adaptive, AdaptiveConfig, AdaptiveFriction};
pub use blend::Blend;
pub use clock::{Clock, CostClock, Costs, Operation, WallClock};
pub use controller::{
    Controller, ControllerConfig, Law, Measured, OverrunPolicy, Reference, Schedule,
    TrainingAcceleration,
};
pub use envelope::Envelope;
pub use error::{ControlError, Result};
pub use gains::Gains;
pub use inverse_model::{InverseModel, Output, RbdModel};
pub use learners::{LwprModel, RbdPrior, SogpModel, SpgpModel, gp_prior, lwpr_prior};
pub use stats::{Counters, Latency, TickReport};
