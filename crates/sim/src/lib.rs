//! # invdyn-sim
//!
//! Fixed-step simulation of a manipulator: the plant (forward dynamics of the true model,
//! friction, DC motors, payloads), the sensors a controller sees (encoders, noise,
//! filtered differences), the thesis' trajectories, and MCAP logs.
//!
//! The simulator owns time stepping; it knows nothing of controllers. A loop reads the
//! sensors, asks its controller for a command and steps the plant:
//!
//! ```
//! use invdyn_dynamics::Model;
//! use invdyn_sim::{Plant, PlantConfig, Sensors, SensorConfig, Measurement};
//! use invdyn_sim::trajectory::PersistentExcitation;
//!
//! let model = Model::load("puma560")?;
//! let pe = PersistentExcitation { a: vec![0.0, 0.8, -1.5, 0.0, 0.5, 0.0], b: vec![0.05; 6],
//!                                 w: 1.0, form: Default::default() };
//! let traj = pe.tabulate(1e-3, 0.2)?;
//! let mut plant = Plant::new(model.clone(), PlantConfig::default())?;
//! plant.reset(traj.sample(0).0, traj.sample(0).1)?;
//! let mut sensors = Sensors::new(&model, 1e-3, SensorConfig::default())?;
//! let mut m = Measurement::zeros(6);
//! let mut tau = vec![0.0; 6];
//! for k in 0..200 {
//!     sensors.measure(plant.q(), plant.qd(), plant.qdd(), &mut m)?;
//!     let (q_des, qd_des, _) = traj.sample(k);
//!     for i in 0..6 {                       // PD on the tracking error (2.30)
//!         tau[i] = 400.0 * (q_des[i] - m.q[i]) + 40.0 * (qd_des[i] - m.qd[i]);
//!     }
//!     plant.step(&tau)?;
//! }
//! assert!((plant.time() - 0.2).abs() < 1e-12);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```
#![forbid(unsafe_code)]
#![warn(missing_docs)]
#![allow(clippy::needless_range_loop)]

pub mod butterworth;
pub mod error;
pub mod friction;
pub mod integrator;
pub mod limits;
pub mod log;
pub mod plant;
pub mod sensors;
pub mod trajectory;

pub use error::{Result, SimError};
pub use friction::CoulombModel;
pub use integrator::Integrator;
pub use log::{Channel, LogCompression, McapLog};
pub use plant::{Actuation, Plant, PlantConfig};
pub use sensors::{Measurement, SensorConfig, Sensors};
