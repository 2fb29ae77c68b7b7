//! Motor babbling (thesis 4.3): random points of a joint-space region, reached by
//! minimum-jerk moves, about each of which the joints execute small sinusoids.
//!
//! Per visited point `p`, during the dwell the joints follow
//! `q_i = p_i + A_i sin(2 pi f_i tau + phi_i) sin^4(pi tau / T_dwell)`, the envelope
//! starting and ending with zero value, slope and curvature, so position, velocity and
//! acceleration stay continuous across moves and dwells. Frequencies and
//! phases are spread over the joints (`f_i = f (1 + 0.37 i)`, random phases) so the
//! joints do not move in lock step. Everything is drawn from a seeded generator.

use rand::rngs::Xoshiro256PlusPlus;
use rand::{RngExt, SeedableRng};
use serde::{Deserialize, Serialize};

use super::{JointTrajectory, min_jerk};
use invdyn_dynamics::MAX_DOF;

use super::sample_count;
use crate::error::{Result, check_dt, invalid, positive};
use crate::limits::MAX_TRAJECTORY_VALUES;

/// Settings of a babbling trajectory.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Babbling {
    /// Lower corner of the region, per joint.
    pub lower: Vec<f64>,
    /// Upper corner of the region, per joint.
    pub upper: Vec<f64>,
    /// Where the motion starts (the arm's initial configuration).
    pub start: Vec<f64>,
    /// Number of random points visited.
    pub points: usize,
    /// Duration of each move between points, s.
    pub move_time: f64,
    /// Duration of the sinusoids about each point, s.
    pub dwell_time: f64,
    /// Sinusoid amplitude per joint, rad.
    pub amplitude: Vec<f64>,
    /// Base sinusoid frequency, Hz.
    pub frequency: f64,
    /// Seed of the random points and phases.
    pub seed: u64,
}

impl Babbling {
    /// Validates the settings.
    pub fn validate(&self) -> Result<()> {
        let n = self.start.len();
        if n == 0 || self.lower.len() != n || self.upper.len() != n || self.amplitude.len() != n {
            return Err(invalid(
                "babbling",
                "lower, upper, start and amplitude need one value per joint",
            ));
        }
        if n > MAX_DOF {
            return Err(invalid(
                "babbling",
                format!("has {n} joints; at most {MAX_DOF} (MAX_DOF)"),
            ));
        }
        for (name, v) in [("start", &self.start), ("amplitude", &self.amplitude)] {
            if let Some(i) = v.iter().position(|x| !x.is_finite()) {
                return Err(invalid(
                    format!("babbling.{name}[{i}]"),
                    format!("must be finite, got {}", crate::error::Num(v[i])),
                ));
            }
        }
        for i in 0..n {
            if !(self.lower[i].is_finite()
                && self.upper[i].is_finite()
                && self.lower[i] <= self.upper[i])
            {
                return Err(invalid(
                    format!("babbling.lower/upper[{i}]"),
                    "need finite lower <= upper",
                ));
            }
        }
        // Every point is a row of `n` values, kept while tabulating.
        let max_points = MAX_TRAJECTORY_VALUES / n;
        if self.points == 0 || self.points > max_points {
            return Err(invalid(
                "babbling.points",
                format!(
                    "must be in 1..={max_points} (MAX_TRAJECTORY_VALUES / joints), got {}",
                    self.points
                ),
            ));
        }
        positive("babbling.move_time", self.move_time)?;
        positive("babbling.dwell_time", self.dwell_time)?;
        positive("babbling.frequency", self.frequency)?;
        Ok(())
    }

    /// Total duration, s.
    pub fn duration(&self) -> f64 {
        self.points as f64 * (self.move_time + self.dwell_time)
    }

    /// Tabulates the trajectory at period `dt`, ending at rest at the last point. The
    /// number of samples, `duration / dt + 1`, must fit
    /// [`crate::limits::MAX_TRAJECTORY_VALUES`], checked before anything is allocated.
    pub fn tabulate(&self, dt: f64) -> Result<JointTrajectory> {
        self.validate()?;
        check_dt("dt", dt)?;
        let n = self.start.len();
        let len = sample_count("babbling duration", self.duration(), dt, n, 1)?;
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(self.seed);
        let mut points = Vec::with_capacity(self.points + 1);
        points.push(self.start.clone());
        let mut phases = Vec::with_capacity(self.points);
        for _ in 0..self.points {
            points.push(
                (0..n)
                    .map(|i| self.lower[i] + rng.random::<f64>() * (self.upper[i] - self.lower[i]))
                    .collect::<Vec<f64>>(),
            );
            phases.push(
                (0..n)
                    .map(|_| rng.random::<f64>() * std::f64::consts::TAU)
                    .collect::<Vec<f64>>(),
            );
        }
        let seg = self.move_time + self.dwell_time;
        JointTrajectory::tabulate(n, dt, len, false, |t, q, qd, qdd| {
            let k = ((t / seg).floor() as usize).min(self.points - 1);
            let tau = t - k as f64 * seg;
            let (from, to) = (&points[k], &points[k + 1]);
            if tau < self.move_time {
                let (s, sd, sdd) = min_jerk(tau / self.move_time);
                let (m1, m2) = (
                    1.0 / self.move_time,
                    1.0 / (self.move_time * self.move_time),
                );
                for i in 0..n {
                    let d = to[i] - from[i];
                    q[i] = from[i] + d * s;
                    qd[i] = d * sd * m1;
                    qdd[i] = d * sdd * m2;
                }
            } else {
                let tau = (tau - self.move_time).min(self.dwell_time);
                let td = self.dwell_time;
                let pi = std::f64::consts::PI;
                // envelope e = sin^4(pi tau / td) and its derivatives
                let (se, ce) = (pi * tau / td).sin_cos();
                let (s2, c2) = (se * se, ce * ce);
                let e = s2 * s2;
                let ed = 4.0 * s2 * se * ce * pi / td;
                let edd = (12.0 * s2 * c2 - 4.0 * s2 * s2) * (pi / td).powi(2);
                for i in 0..n {
                    let w = std::f64::consts::TAU * self.frequency * (1.0 + 0.37 * i as f64);
                    let (s, c) = (w * tau + phases[k][i]).sin_cos();
                    let a = self.amplitude[i];
                    q[i] = to[i] + a * s * e;
                    qd[i] = a * (w * c * e + s * ed);
                    qdd[i] = a * (-w * w * s * e + 2.0 * w * c * ed + s * edd);
                }
            }
        })
    }
}
