//! The figure-8 of thesis eqs. (4.1) and (6.1), with the sinusoidal wrist orientation of
//! Simulation I.
//!
//! (4.1) as printed reads `x = w8/2 sin(2 pi t / K_c) + x_i`, but the text says `2 pi/K_c`
//! is the duration of one cycle and pairs `K_c = 1.57` with 0.25 Hz and `K_c = 2.09` with
//! 0.3 Hz: `K_c` is the angular frequency. We implement the reading the numbers support:
//!
//! ```text
//! x = w8/2 sin(K_c t) + x_i,   y = l8/2 cos(2 K_c t) + y_i - l8/2,   z = z_i      (4.1)
//! ```
//!
//! so the path starts at `(x_i, y_i, z_i)` and repeats every `2 pi / K_c` seconds.
//!
//! Note: as printed, with `x ~ sin(K_c t)` and `y ~ cos(2 K_c t) = 1 - 2 sin^2(K_c t)`,
//! the curve is not a figure-eight but a parabolic arch `y - y_i = -l8 ((x - x_i)/(w8/2))^2`
//! traversed back and forth (a true 1:2 Lissajous eight would have `sin(2 K_c t)` for
//! `y`). The default, [`Figure8Shape::AsPrinted`], implements the equations as printed,
//! since they are all the thesis states of what it ran; [`Figure8Shape::Lissajous`] is
//! the eight its figures draw, in the same `w8` by `l8` box:
//!
//! ```text
//! x = w8/2 sin(K_c t) + x_i,   y = l8/2 sin(2 K_c t) + y_i - l8/2,   z = z_i
//! ```
//!
//! starting at the crossing `(x_i, y_i - l8/2, z_i)`.
//! (6.1) is the same curve with `K_c = 2 pi / T_c`, `w8 = 0.2`, `l8 = 0.4` and start
//! `(-0.47, 0.2, 0.29)`: `x = 0.1 sin(2 pi t/T_c) - 0.47, y = 0.2 cos(4 pi t/T_c), z = 0.29`.

use nalgebra::{Unit, UnitQuaternion, Vector3};
use serde::{Deserialize, Serialize};

use super::task::TaskPath;

/// A sinusoidal oscillation of the tool orientation about a fixed axis:
/// `R(t) = base * Rot(axis, amplitude sin(omega t))`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct WristOscillation {
    /// Orientation at the centre of the oscillation (world frame).
    pub base: UnitQuaternion<f64>,
    /// Axis of the oscillation, in the `base` frame.
    pub axis: Unit<Vector3<f64>>,
    /// Amplitude, rad.
    pub amplitude: f64,
    /// Angular frequency `omega`, rad/s.
    pub angular_frequency: f64,
}

impl WristOscillation {
    fn angle(&self, t: f64) -> (f64, f64, f64) {
        let (s, c) = (self.angular_frequency * t).sin_cos();
        let w = self.angular_frequency;
        (
            self.amplitude * s,
            self.amplitude * w * c,
            -self.amplitude * w * w * s,
        )
    }
    fn world_axis(&self) -> Vector3<f64> {
        self.base * self.axis.into_inner()
    }
}

/// Which curve a [`Figure8`] traces.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Figure8Shape {
    /// (4.1)/(6.1) as printed: `y ~ cos(2 K_c t)`, a parabolic arch traversed back and
    /// forth.
    #[default]
    AsPrinted,
    /// A 1:2 Lissajous figure-eight, `y ~ sin(2 K_c t)`, in the same box.
    Lissajous,
}

/// The figure-8 path (4.1).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Figure8 {
    /// Width `w8`, m (x extent).
    pub width: f64,
    /// Length `l8`, m (y extent).
    pub length: f64,
    /// Start point `(x_i, y_i, z_i)`, world frame, m.
    pub start: Vector3<f64>,
    /// Angular frequency `K_c`, rad/s (one cycle lasts `2 pi / K_c`).
    pub angular_frequency: f64,
    /// Optional wrist orientation (full-pose IK); `None` for position only.
    pub orientation: Option<WristOscillation>,
    /// The curve (default: as printed).
    #[serde(default)]
    pub shape: Figure8Shape,
}

impl Figure8 {
    /// Thesis chapter 6, eq. (6.1), with cycle duration `t_c` seconds (8 s, 5 s there).
    pub fn thesis_ch6(t_c: f64) -> Self {
        Self {
            width: 0.2,
            length: 0.4,
            start: Vector3::new(-0.47, 0.2, 0.29),
            angular_frequency: 2.0 * std::f64::consts::PI / t_c,
            orientation: None,
            shape: Figure8Shape::AsPrinted,
        }
    }

    /// Thesis chapter 4, Simulation I: `w8 = l8 = 0.2` m, `K_c` 1.57 (0.25 Hz) or 2.09
    /// (0.3 Hz), from `start` (the thesis' `[-0.3, 0.1, 0]` in its base frame).
    pub fn thesis_ch4(k_c: f64, start: Vector3<f64>) -> Self {
        Self {
            width: 0.2,
            length: 0.2,
            start,
            angular_frequency: k_c,
            orientation: None,
            shape: Figure8Shape::AsPrinted,
        }
    }

    /// The same path traced as `shape`.
    pub fn with_shape(mut self, shape: Figure8Shape) -> Self {
        self.shape = shape;
        self
    }

    /// The same path with a wrist oscillation.
    pub fn with_orientation(mut self, o: WristOscillation) -> Self {
        self.orientation = Some(o);
        self
    }
}

impl TaskPath for Figure8 {
    fn position(&self, t: f64) -> Vector3<f64> {
        let k = self.angular_frequency;
        let (s2, c2) = (2.0 * k * t).sin_cos();
        let y = match self.shape {
            Figure8Shape::AsPrinted => c2,
            Figure8Shape::Lissajous => s2,
        };
        Vector3::new(
            0.5 * self.width * (k * t).sin() + self.start.x,
            0.5 * self.length * y + self.start.y - 0.5 * self.length,
            self.start.z,
        )
    }
    fn velocity(&self, t: f64) -> Vector3<f64> {
        let k = self.angular_frequency;
        let (s2, c2) = (2.0 * k * t).sin_cos();
        let dy = match self.shape {
            Figure8Shape::AsPrinted => -s2,
            Figure8Shape::Lissajous => c2,
        };
        Vector3::new(
            0.5 * self.width * k * (k * t).cos(),
            self.length * k * dy,
            0.0,
        )
    }
    fn acceleration(&self, t: f64) -> Vector3<f64> {
        let k = self.angular_frequency;
        let (s2, c2) = (2.0 * k * t).sin_cos();
        let ddy = match self.shape {
            Figure8Shape::AsPrinted => -c2,
            Figure8Shape::Lissajous => -s2,
        };
        Vector3::new(
            -0.5 * self.width * k * k * (k * t).sin(),
            2.0 * self.length * k * k * ddy,
            0.0,
        )
    }
    fn orientation(&self, t: f64) -> Option<UnitQuaternion<f64>> {
        self.orientation
            .map(|o| o.base * UnitQuaternion::from_axis_angle(&o.axis, o.angle(t).0))
    }
    fn angular_velocity(&self, t: f64) -> Vector3<f64> {
        self.orientation
            .map_or(Vector3::zeros(), |o| o.world_axis() * o.angle(t).1)
    }
    fn angular_acceleration(&self, t: f64) -> Vector3<f64> {
        self.orientation
            .map_or(Vector3::zeros(), |o| o.world_axis() * o.angle(t).2)
    }
    fn period(&self) -> Option<f64> {
        let p = 2.0 * std::f64::consts::PI / self.angular_frequency;
        // The wrist oscillation must repeat with the path for the whole to be periodic.
        match self.orientation {
            Some(o) => {
                let ratio = o.angular_frequency / self.angular_frequency;
                ((ratio - ratio.round()).abs() < 1e-12 && ratio.round() >= 1.0).then_some(p)
            }
            None => Some(p),
        }
    }
}
