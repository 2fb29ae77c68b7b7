//! Rigid-body inertial parameters: mass, centre of mass and rotational inertia.

use nalgebra::{Isometry3, Matrix3, Vector3};
use serde::{Deserialize, Serialize};

use crate::error::{DynamicsError, Num, Result, invalid};
use crate::limits::{
    INERTIA_TRIANGLE_TOLERANCE, MAX_EXTENT, MAX_LENGTH, MAX_LINK_INERTIA, MAX_LINK_MASS,
};

/// Number of standard inertial parameters of one rigid body (see [`Inertial::parameters`]).
pub const N_INERTIAL_PARAMETERS: usize = 10;

/// Inertial parameters of one rigid body, expressed in some body-fixed frame.
///
/// `inertia` is the rotational inertia about the centre of mass, with the axes of the
/// body frame (the convention of URDF's `<inertial>` after its rotation is applied, and of
/// the Robotics Toolbox's `Link.I`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Inertial {
    /// Mass in kg, in `[0, MAX_LINK_MASS]` (zero is accepted: a massless link; see
    /// [`crate::limits`]).
    pub mass: f64,
    /// Centre of mass in the body frame, m.
    pub com: Vector3<f64>,
    /// Inertia tensor about the centre of mass, body-frame axes, kg m^2.
    pub inertia: Matrix3<f64>,
}

impl Default for Inertial {
    fn default() -> Self {
        Self::zero()
    }
}

impl Inertial {
    /// A body with no mass and no inertia.
    pub fn zero() -> Self {
        Self {
            mass: 0.0,
            com: Vector3::zeros(),
            inertia: Matrix3::zeros(),
        }
    }

    /// A point mass at `com`.
    pub fn point_mass(mass: f64, com: Vector3<f64>) -> Self {
        Self {
            mass,
            com,
            inertia: Matrix3::zeros(),
        }
    }

    /// Checks that the body is physical (see [`crate::limits`] for the rules and bounds):
    /// finite mass in `[0, MAX_LINK_MASS]`, a centre of mass with finite coordinates of
    /// magnitude at most `MAX_LENGTH`, a finite, symmetric, positive semi-definite inertia
    /// whose largest principal moment is at most `MAX_LINK_INERTIA`, and, for a body with
    /// mass, the triangle inequality of its principal moments (within
    /// `INERTIA_TRIANGLE_TOLERANCE` of the trace). A massless body may carry inertia
    /// that is not a mass distribution (the PUMA 560's link 1); it must still be
    /// symmetric, positive semi-definite and bounded.
    ///
    /// `field` names the body in error messages (`{field}.mass`, `{field}.com[1]`,
    /// `{field}.inertia`); each message gives the value and what is allowed.
    pub fn validate(&self, field: &str) -> Result<()> {
        match self.fault() {
            None => Ok(()),
            Some(f) => Err(f.to_error(field)),
        }
    }

    /// True when [`Inertial::validate`] accepts the body. Allocates nothing.
    pub fn is_physical(&self) -> bool {
        self.fault().is_none()
    }

    /// [`Inertial::validate`] for a body of a model's chain form, whose centre of mass
    /// is a composed position bounded by [`crate::limits::MAX_EXTENT`] instead of
    /// `MAX_LENGTH`.
    pub(crate) fn validate_in_chain(&self, field: &str) -> Result<()> {
        match self.fault_with(MAX_EXTENT, true) {
            None => Ok(()),
            Some(f) => Err(f.to_error(field)),
        }
    }

    /// The first rule of [`Inertial::validate`] the body breaks, without allocating.
    pub(crate) fn fault(&self) -> Option<InertialFault> {
        self.fault_with(MAX_LENGTH, true)
    }

    /// [`Inertial::fault`] with centre-of-mass coordinates bounded by `max_length`, and
    /// the triangle inequality checked only when `triangle` is set.
    pub(crate) fn fault_with(&self, max_length: f64, triangle: bool) -> Option<InertialFault> {
        let m = self.mass;
        if !(m.is_finite() && (0.0..=MAX_LINK_MASS).contains(&m)) {
            return Some(InertialFault::Mass(m));
        }
        for (axis, &value) in self.com.iter().enumerate() {
            if !(value.is_finite() && value.abs() <= max_length) {
                return Some(InertialFault::Com {
                    axis,
                    value,
                    max: max_length,
                });
            }
        }
        let i = &self.inertia;
        for r in 0..3 {
            for c in 0..3 {
                let value = i[(r, c)];
                if !value.is_finite() {
                    return Some(InertialFault::InertiaNotFinite {
                        row: r,
                        col: c,
                        value,
                    });
                }
                if value.abs() > MAX_LINK_INERTIA {
                    return Some(InertialFault::InertiaTooLarge { value });
                }
            }
        }
        let scale = i.abs().max().max(1e-300);
        for (r, c) in [(0, 1), (0, 2), (1, 2)] {
            if (i[(r, c)] - i[(c, r)]).abs() > 1e-9 * scale {
                return Some(InertialFault::NotSymmetric {
                    row: r,
                    col: c,
                    upper: i[(r, c)],
                    lower: i[(c, r)],
                });
            }
        }
        let sym = (i + i.transpose()) * 0.5;
        let eig = sym.symmetric_eigenvalues();
        let (min, max) = (eig.min(), eig.max());
        let tol = 1e-12 * scale.max(1.0);
        if min < -tol {
            return Some(InertialFault::NotPsd { min });
        }
        if max > MAX_LINK_INERTIA {
            return Some(InertialFault::InertiaTooLarge { value: max });
        }
        let trace = eig.sum();
        if triangle && m > 0.0 && max > 0.5 * (1.0 + INERTIA_TRIANGLE_TOLERANCE) * trace + tol {
            let mut moments = [eig[0], eig[1], eig[2]];
            moments.sort_by(|a, b| b.total_cmp(a));
            return Some(InertialFault::Triangle { moments });
        }
        None
    }

    /// The same body expressed in another frame: `pose` maps coordinates of the current
    /// frame into the new frame (`x_new = pose * x_old`).
    pub fn transformed(&self, pose: &Isometry3<f64>) -> Self {
        let r = pose.rotation.to_rotation_matrix();
        let r = r.matrix();
        Self {
            mass: self.mass,
            com: (pose * nalgebra::Point3::from(self.com)).coords,
            inertia: r * self.inertia * r.transpose(),
        }
    }

    /// Merges two bodies expressed in the same frame (parallel-axis theorem).
    pub fn merged(&self, other: &Inertial) -> Self {
        let m = self.mass + other.mass;
        if m <= 0.0 {
            // Two massless bodies: inertias add about any point.
            return Self {
                mass: 0.0,
                com: Vector3::zeros(),
                inertia: self.inertia + other.inertia,
            };
        }
        let c = (self.com * self.mass + other.com * other.mass) / m;
        let shift = |b: &Inertial| {
            let d = b.com - c;
            b.inertia + (Matrix3::identity() * d.dot(&d) - d * d.transpose()) * b.mass
        };
        Self {
            mass: m,
            com: c,
            inertia: shift(self) + shift(other),
        }
    }

    /// First moment of mass `h = m c`.
    #[inline]
    pub fn first_moment(&self) -> Vector3<f64> {
        self.com * self.mass
    }

    /// Inertia about the frame origin: `I_o = I_c + m (|c|^2 1 - c c^T)`.
    #[inline]
    pub fn inertia_about_origin(&self) -> Matrix3<f64> {
        let c = self.com;
        self.inertia + (Matrix3::identity() * c.dot(&c) - c * c.transpose()) * self.mass
    }

    /// The 10 standard inertial parameters, in Pinocchio's order:
    /// `[m, m c_x, m c_y, m c_z, I_xx, I_xy, I_yy, I_xz, I_yz, I_zz]` with the inertia
    /// taken about the frame **origin** (not the centre of mass). These are the
    /// parameters in which the dynamics is linear (2.24).
    pub fn parameters(&self) -> [f64; N_INERTIAL_PARAMETERS] {
        let h = self.first_moment();
        let i = self.inertia_about_origin();
        [
            self.mass,
            h.x,
            h.y,
            h.z,
            i[(0, 0)],
            i[(0, 1)],
            i[(1, 1)],
            i[(0, 2)],
            i[(1, 2)],
            i[(2, 2)],
        ]
    }

    /// Inverse of [`Inertial::parameters`]. A zero mass with a non-zero first moment is
    /// rejected.
    pub fn from_parameters(p: &[f64; N_INERTIAL_PARAMETERS]) -> Result<Self> {
        let out = Self::from_parameters_unvalidated(p)
            .ok_or_else(|| invalid("parameters", "zero mass with a non-zero first moment"))?;
        out.validate("parameters")?;
        Ok(out)
    }

    /// The body of 10 parameters without validation; `None` for a zero (or non-positive)
    /// mass with a non-zero first moment. Allocates nothing.
    pub(crate) fn from_parameters_unvalidated(p: &[f64; N_INERTIAL_PARAMETERS]) -> Option<Self> {
        let m = p[0];
        let h = Vector3::new(p[1], p[2], p[3]);
        let io = Matrix3::new(p[4], p[5], p[7], p[5], p[6], p[8], p[7], p[8], p[9]);
        let com = if m > 0.0 {
            h / m
        } else if h.norm() == 0.0 {
            Vector3::zeros()
        } else {
            return None;
        };
        let inertia = io - (Matrix3::identity() * com.dot(&com) - com * com.transpose()) * m;
        Some(Self {
            mass: m,
            com,
            inertia,
        })
    }

    /// Every inertial parameter (mass, first moment, inertia) multiplied by `factor`;
    /// the centre of mass is unchanged.
    pub fn scaled(&self, factor: f64) -> Self {
        Self {
            mass: self.mass * factor,
            com: self.com,
            inertia: self.inertia * factor,
        }
    }
}

/// The first physical rule an [`Inertial`] breaks (see [`Inertial::validate`]); plain
/// data, formatted into an error only when one is reported.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) enum InertialFault {
    /// Mass not finite, negative or above `MAX_LINK_MASS`.
    Mass(f64),
    /// A COM coordinate not finite or above `MAX_LENGTH`.
    Com { axis: usize, value: f64, max: f64 },
    /// An inertia entry not finite.
    InertiaNotFinite { row: usize, col: usize, value: f64 },
    /// An inertia entry or principal moment above `MAX_LINK_INERTIA`.
    InertiaTooLarge { value: f64 },
    /// `I[row][col] != I[col][row]`.
    NotSymmetric {
        row: usize,
        col: usize,
        upper: f64,
        lower: f64,
    },
    /// Smallest eigenvalue negative.
    NotPsd { min: f64 },
    /// Principal moments (largest first) break the triangle inequality.
    Triangle { moments: [f64; 3] },
}

impl InertialFault {
    /// The error for body `field`.
    pub(crate) fn to_error(self, field: &str) -> DynamicsError {
        match self {
            InertialFault::Mass(v) => invalid(
                format!("{field}.mass"),
                format!(
                    "must be finite, >= 0 and <= {MAX_LINK_MASS:e} kg (MAX_LINK_MASS), got {}",
                    Num(v)
                ),
            ),
            InertialFault::Com { axis, value, max } => invalid(
                format!("{field}.com[{axis}]"),
                format!(
                    "must be finite with magnitude <= {max:e} m ({}), got {}",
                    if max == MAX_LENGTH {
                        "MAX_LENGTH"
                    } else {
                        "MAX_EXTENT, in the chain form"
                    },
                    Num(value)
                ),
            ),
            InertialFault::InertiaNotFinite { row, col, value } => invalid(
                format!("{field}.inertia[{row}][{col}]"),
                format!("must be finite, got {value}"),
            ),
            InertialFault::InertiaTooLarge { value } => invalid(
                format!("{field}.inertia"),
                format!(
                    "has an entry or principal moment of {value:e} kg m^2; at most \
                     {MAX_LINK_INERTIA:e} (MAX_LINK_INERTIA) is allowed"
                ),
            ),
            InertialFault::NotSymmetric {
                row,
                col,
                upper,
                lower,
            } => invalid(
                format!("{field}.inertia"),
                format!(
                    "must be symmetric, but [{row}][{col}] = {} and [{col}][{row}] = {}",
                    Num(upper),
                    Num(lower)
                ),
            ),
            InertialFault::NotPsd { min } => invalid(
                format!("{field}.inertia"),
                format!(
                    "is not positive semi-definite (smallest eigenvalue {min:e}); principal \
                     moments must be >= 0"
                ),
            ),
            InertialFault::Triangle { moments: [a, b, c] } => invalid(
                format!("{field}.inertia"),
                format!(
                    "violates the triangle inequality of principal moments ({}, {}, {}): \
                     {} + {} < {}; a body with mass needs I1 + I2 >= I3 for every ordering \
                     (tolerance {} % of the trace, INERTIA_TRIANGLE_TOLERANCE; only massless \
                     links are exempt)",
                    Num(a),
                    Num(b),
                    Num(c),
                    Num(b),
                    Num(c),
                    Num(a),
                    INERTIA_TRIANGLE_TOLERANCE * 100.0
                ),
            ),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Translation3, UnitQuaternion};

    #[test]
    fn parallel_axis_merge_of_two_point_masses() {
        let a = Inertial::point_mass(1.0, Vector3::new(1.0, 0.0, 0.0));
        let b = Inertial::point_mass(1.0, Vector3::new(-1.0, 0.0, 0.0));
        let c = a.merged(&b);
        assert_eq!(c.mass, 2.0);
        assert!(c.com.norm() < 1e-15);
        assert!((c.inertia - Matrix3::from_diagonal(&Vector3::new(0.0, 2.0, 2.0))).norm() < 1e-15);
    }

    #[test]
    fn parameters_round_trip_and_transform() {
        let body = Inertial {
            mass: 2.5,
            com: Vector3::new(0.1, -0.2, 0.3),
            inertia: Matrix3::new(0.3, 0.01, 0.02, 0.01, 0.2, 0.03, 0.02, 0.03, 0.1),
        };
        let back = Inertial::from_parameters(&body.parameters()).unwrap();
        assert!((back.inertia - body.inertia).norm() < 1e-14);
        assert!((back.com - body.com).norm() < 1e-15);
        let pose = Isometry3::from_parts(
            Translation3::new(0.5, 0.1, -0.2),
            UnitQuaternion::from_euler_angles(0.3, -0.4, 1.1),
        );
        let t = body.transformed(&pose).transformed(&pose.inverse());
        assert!((t.inertia - body.inertia).norm() < 1e-14);
        assert!((t.com - body.com).norm() < 1e-14);
    }

    #[test]
    fn rejects_bad_bodies() {
        let mut b = Inertial::point_mass(-1.0, Vector3::zeros());
        assert!(
            b.validate("link")
                .unwrap_err()
                .to_string()
                .contains("link.mass")
        );
        b.mass = 1.0;
        b.inertia = Matrix3::from_diagonal(&Vector3::new(1.0, -1.0, 1.0));
        assert!(
            b.validate("link")
                .unwrap_err()
                .to_string()
                .contains("positive semi-definite")
        );
        b.inertia = Matrix3::new(1.0, 0.5, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0);
        assert!(
            b.validate("link")
                .unwrap_err()
                .to_string()
                .contains("symmetric")
        );
        b.inertia = Matrix3::identity();
        b.com.x = f64::NAN;
        assert!(b.validate("link").is_err());
    }
}
