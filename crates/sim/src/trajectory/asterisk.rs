//! The "asterisk" (star) of thesis 5.3.1: from a centre point, straight out and back in
//! eight directions of the horizontal plane in turn, each stroke a minimum-jerk segment
//! (zero velocity and acceleration at both ends), optionally with a fixed orientation.

use nalgebra::{UnitQuaternion, Vector3};
use serde::{Deserialize, Serialize};

use super::min_jerk;
use super::task::TaskPath;

/// The asterisk path.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Asterisk {
    /// Centre, world frame, m.
    pub centre: Vector3<f64>,
    /// Length of each ray, m.
    pub radius: f64,
    /// Duration of one stroke (out, or back), s.
    pub stroke_time: f64,
    /// Direction of the first ray, rad from the world x axis; the others follow every 45
    /// degrees counter-clockwise.
    pub first_direction: f64,
    /// Fixed tool orientation (full-pose IK), or `None` for position only.
    pub orientation: Option<UnitQuaternion<f64>>,
}

impl Asterisk {
    /// Ray index, signed progress along the ray (0 at the centre, 1 at the tip) and its
    /// time derivatives.
    fn progress(&self, t: f64) -> (usize, f64, f64, f64) {
        let period = 16.0 * self.stroke_time;
        let t = t.rem_euclid(period);
        let stroke = ((t / self.stroke_time).floor() as usize).min(15);
        let u = (t - stroke as f64 * self.stroke_time) / self.stroke_time;
        let (s, sd, sdd) = min_jerk(u);
        let (ts, ts2) = (self.stroke_time, self.stroke_time * self.stroke_time);
        if stroke.is_multiple_of(2) {
            (stroke / 2, s, sd / ts, sdd / ts2)
        } else {
            (stroke / 2, 1.0 - s, -sd / ts, -sdd / ts2)
        }
    }

    fn direction(&self, ray: usize) -> Vector3<f64> {
        let a = self.first_direction + ray as f64 * std::f64::consts::FRAC_PI_4;
        Vector3::new(a.cos(), a.sin(), 0.0)
    }
}

impl TaskPath for Asterisk {
    fn position(&self, t: f64) -> Vector3<f64> {
        let (ray, s, _, _) = self.progress(t);
        self.centre + self.direction(ray) * (self.radius * s)
    }
    fn velocity(&self, t: f64) -> Vector3<f64> {
        let (ray, _, sd, _) = self.progress(t);
        self.direction(ray) * (self.radius * sd)
    }
    fn acceleration(&self, t: f64) -> Vector3<f64> {
        let (ray, _, _, sdd) = self.progress(t);
        self.direction(ray) * (self.radius * sdd)
    }
    fn orientation(&self, _t: f64) -> Option<UnitQuaternion<f64>> {
        self.orientation
    }
    fn period(&self) -> Option<f64> {
        Some(16.0 * self.stroke_time)
    }
}
