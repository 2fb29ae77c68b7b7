//! # invdyn-dynamics
//!
//! Rigid-body dynamics of serial manipulators for a 1 kHz control loop: forward
//! kinematics and the geometric Jacobian (thesis 2.1), numerical inverse kinematics
//! (Algorithm 1), recursive Newton-Euler inverse dynamics (Algorithm 2), the joint-space
//! inertia matrix (CRBA), Coriolis and gravity terms (2.21-2.23), forward dynamics,
//! the linear-in-parameters regressor (2.24), friction (2.26) and the DC-motor voltage
//! model (2.27-2.29).
//!
//! The design follows Pinocchio's Model/Data split: a [`Model`] is immutable and
//! validated; a [`Workspace`] holds every scratch buffer, so that after it is made none of
//! the algorithms allocates (counting-allocator tests prove it). Bad input (wrong lengths,
//! NaN, malformed files, unphysical robots) is a [`DynamicsError`] naming what was wrong,
//! never a panic; a model is physical by the documented rules and bounds of [`limits`]
//! (masses, inertias with the triangle inequality, geometry, drives, [`MAX_DOF`]), and
//! a checked computation whose result overflows (finite but huge inputs) is an error
//! ([`DynamicsError::NonFiniteResult`]), never a silent NaN or infinity.
//!
//! ```
//! use invdyn_dynamics::{Model, Workspace, rne, mass_matrix};
//! use nalgebra::DMatrix;
//!
//! let model = Model::load("puma560")?;          // shipped, embedded in the crate
//! let mut ws = Workspace::new(&model);
//! let q = model.pose("qn").unwrap().to_vec();
//! let (qd, qdd) = ([0.1; 6], [0.5; 6]);
//! let mut tau = [0.0; 6];
//! rne(&model, &mut ws, &q, &qd, &qdd, &mut tau)?;   // M qdd + C qd + G
//! let mut m = DMatrix::zeros(6, 6);
//! mass_matrix(&model, &mut ws, &q, &mut m)?;
//! assert!((m.clone() - m.transpose()).norm() < 1e-12);
//! assert!(rne(&model, &mut ws, &q[..5], &qd, &qdd, &mut tau).is_err()); // wrong length
//! # Ok::<(), invdyn_dynamics::DynamicsError>(())
//! ```
#![forbid(unsafe_code)]
#![warn(missing_docs)]
// Index loops mirror the recursions of the thesis (joint i, its parent i-1) and are
// clearer than zipped iterators over five arrays.
#![allow(clippy::needless_range_loop)]

pub mod crba;
pub mod dh;
pub mod drive;
pub mod edit;
pub mod error;
pub mod forward;
pub mod ik;
pub mod inertial;
pub mod kinematics;
pub mod limits;
pub mod model;
pub mod regressor;
pub mod rne;
pub mod robot_file;
pub mod terms;
pub mod urdf;
pub mod voltage;
pub mod workspace;

pub use crba::{mass_matrix, mass_matrix_full};
pub use dh::{DhLink, DhRobot};
pub use drive::{DcMotor, Drive};
pub use edit::{LinkErrors, ParameterError};
pub use error::{DynamicsError, Result};
pub use forward::{forward_dynamics, forward_dynamics_full, solve_mass};
pub use ik::{IkOptions, IkSolution, IkTarget, inverse_kinematics};
pub use inertial::Inertial;
pub use kinematics::{forward_kinematics, forward_kinematics_and_jacobian, jacobian, link_pose};
pub use limits::{
    INERTIA_TRIANGLE_TOLERANCE, MAX_DOF, MAX_EXTENT, MAX_GEAR_RATIO, MAX_LENGTH, MAX_LINK_INERTIA,
    MAX_LINK_MASS, MAX_URDF_LINKS,
};
pub use model::{JointKind, JointSpec, Model, ModelSpec};
pub use rne::{rne, rne_with_gravity};
pub use terms::{
    coriolis_matrix, coriolis_torque, friction_torque, gravity_torque, inverse_dynamics,
    kinetic_energy, potential_energy,
};
pub use voltage::{forward_dynamics_voltage, motor_voltages};
pub use workspace::Workspace;

impl Model {
    /// Loads a shipped robot by name (`puma560`, `crs_a460`) or a robot file / URDF by path.
    pub fn load(name_or_path: &str) -> Result<Model> {
        robot_file::load(name_or_path)
    }
}
