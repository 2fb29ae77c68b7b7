//! How the GP learners' initial hyperparameters are chosen (definition key
//! `hyper_init`), and thesis 5.3's protocol: initial hyperparameters optimised offline on
//! a motor-babbling batch, then refined online.
//!
//! The batch is recorded along a babbling trajectory (thesis 4.3: random points of a
//! joint-space region reached by minimum-jerk moves, small sinusoids about each) over
//! the region of the task's joint motion widened by a margin. The torques are the true
//! arm's inverse dynamics (rigid body, armature and friction) at the trajectory's
//! positions, velocities and accelerations: what perfect sensors would record while the
//! arm babbles. Every `stride`-th sample is kept. The GPs only take hyperparameters from
//! it ([`invdyn_sogp::Sogp::initialise_hyperparameters`]); their posteriors start empty.

use invdyn_controller::{InverseModel, Output, RbdModel};
use invdyn_dynamics::Model;
use invdyn_sim::trajectory::{Babbling, JointTrajectory};
use nalgebra::DMatrix;
use serde::{Deserialize, Serialize};

use super::ExperimentError;
use super::limits::{self, bad, count, positive};

/// Most babbling points of a batch.
pub const MAX_BABBLING_POINTS: usize = 1000;

/// The initialisation of the GPs' hyperparameters.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum HyperInit {
    /// Fixed defaults until the first online optimisation, which starts from values
    /// chosen from the data it sees.
    #[default]
    Data,
    /// Optimised offline on a motor-babbling batch (`[babbling]`), thesis 5.3.
    Babbling,
}

impl HyperInit {
    /// How the tables name it.
    pub fn label(self) -> &'static str {
        match self {
            HyperInit::Data => "hyp. from data",
            HyperInit::Babbling => "hyp. from babbling",
        }
    }
}

/// The babbling batch of `hyper_init = "babbling"` (key `[babbling]`).
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BabblingBatch {
    /// The region babbled: the task's joint range widened by this on each side, rad.
    pub margin: f64,
    /// Random points visited (`1..=MAX_BABBLING_POINTS`).
    pub points: usize,
    /// Move time between points, s.
    pub move_time: f64,
    /// Dwell time of the sinusoids about each point, s.
    pub dwell_time: f64,
    /// Sinusoid amplitude, rad (every joint).
    pub amplitude: f64,
    /// Sinusoid base frequency, Hz.
    pub frequency: f64,
    /// Keep every this many 1 kHz samples.
    pub stride: usize,
    /// Seed of the babbling points and phases.
    pub seed: u64,
}

impl BabblingBatch {
    /// Checks every value, and the trajectory's length against
    /// [`limits::MAX_TRAJECTORY_S`].
    pub fn validate(&self) -> Result<(), ExperimentError> {
        positive("babbling.margin", self.margin)?;
        count(
            "babbling.points",
            self.points,
            MAX_BABBLING_POINTS,
            "MAX_BABBLING_POINTS",
        )?;
        positive("babbling.move_time", self.move_time)?;
        positive("babbling.dwell_time", self.dwell_time)?;
        positive("babbling.amplitude", self.amplitude)?;
        positive("babbling.frequency", self.frequency)?;
        count("babbling.stride", self.stride, 1000, "1000")?;
        let seconds = self.points as f64 * (self.move_time + self.dwell_time);
        limits::trajectory("babbling", seconds)?;
        Ok(())
    }

    /// The batch on `plant` over the joint range of `task`: inputs `[q, qd, qdd]` and the
    /// plant's torques, one row per kept sample.
    pub fn record(
        &self,
        plant: &Model,
        task: &JointTrajectory,
    ) -> Result<(DMatrix<f64>, DMatrix<f64>), ExperimentError> {
        let n = plant.dof();
        let (mut lower, mut upper) = (vec![f64::INFINITY; n], vec![f64::NEG_INFINITY; n]);
        for k in 0..task.len() {
            for (i, &q) in task.sample(k).0.iter().enumerate() {
                lower[i] = lower[i].min(q - self.margin);
                upper[i] = upper[i].max(q + self.margin);
            }
        }
        let b = Babbling {
            lower,
            upper,
            start: task.sample(0).0.to_vec(),
            points: self.points,
            move_time: self.move_time,
            dwell_time: self.dwell_time,
            amplitude: vec![self.amplitude; n],
            frequency: self.frequency,
            seed: self.seed,
        };
        let traj = b.tabulate(limits::DT).map_err(ExperimentError::sim)?;
        let mut model =
            RbdModel::new(plant.clone(), Output::Torque).map_err(ExperimentError::control)?;
        let rows = traj.len().div_ceil(self.stride);
        let mut x = DMatrix::zeros(rows, 3 * n);
        let mut y = DMatrix::zeros(rows, n);
        let (mut xi, mut tau) = (vec![0.0; 3 * n], vec![0.0; n]);
        for (r, k) in (0..traj.len()).step_by(self.stride).enumerate() {
            let (q, qd, qdd) = traj.sample(k);
            xi[..n].copy_from_slice(q);
            xi[n..2 * n].copy_from_slice(qd);
            xi[2 * n..].copy_from_slice(qdd);
            model
                .predict(&xi, &mut tau)
                .map_err(ExperimentError::control)?;
            for c in 0..3 * n {
                x[(r, c)] = xi[c];
            }
            for c in 0..n {
                y[(r, c)] = tau[c];
            }
        }
        if y.iter().any(|v| !v.is_finite()) {
            return Err(bad("the babbling batch has non-finite torques"));
        }
        Ok((x, y))
    }
}
