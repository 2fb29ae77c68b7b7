//! Rigid-body inertial parameters: mass, centre of mass and rotational inertia.

use nalgebra::{Isometry3, Matrix3, Vector3};
use serde::{Deserialize, Serialize};

use crate::error::{Result, invalid};

/// Number of standard inertial parameters of one rigid body (see [`Inertial::parameters`]).
pub const N_INERTIAL_PARAMETERS: usize = 10;

/// Inertial parameters of one rigid body, expressed in some body-fixed frame.
///
/// `inertia` is the rotational inertia about the centre of mass, with the axes of the
/// body frame (the convention of URDF's `<inertial>` after its rotation is applied, and of
/// the Robotics Toolbox's `Link.I`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Inertial {
    /// Mass in kg (zero is accepted: a massless link).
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

    /// Checks the parameters: finite, non-negative mass, symmetric positive
    /// semi-definite inertia. `field` names the body in error messages.
    ///
    /// The triangle inequality of principal moments is *not* enforced: the Robotics
    /// Toolbox's PUMA 560 (link 1: I = diag(0, 0.35, 0)) violates it, and that model is the
    /// reference of the thesis.
    pub fn validate(&self, field: &str) -> Result<()> {
        if !self.mass.is_finite() || self.mass < 0.0 {
            return Err(invalid(
                format!("{field}.mass"),
                format!("must be finite and >= 0, got {}", self.mass),
            ));
        }
        if self.com.iter().any(|v| !v.is_finite()) {
            return Err(invalid(format!("{field}.com"), "must be finite"));
        }
        let i = &self.inertia;
        if i.iter().any(|v| !v.is_finite()) {
            return Err(invalid(format!("{field}.inertia"), "must be finite"));
        }
        let scale = i.abs().max().max(1e-300);
        if (i - i.transpose()).abs().max() > 1e-9 * scale {
            return Err(invalid(
                format!("{field}.inertia"),
                "must be symmetric".to_string(),
            ));
        }
        let sym = (i + i.transpose()) * 0.5;
        let eig = sym.symmetric_eigenvalues();
        let min = eig.min();
        if min < -1e-12 * scale.max(1.0) {
            return Err(invalid(
                format!("{field}.inertia"),
                format!("is not positive semi-definite (smallest eigenvalue {min:e})"),
            ));
        }
        Ok(())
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
        let m = p[0];
        let h = Vector3::new(p[1], p[2], p[3]);
        let io = Matrix3::new(p[4], p[5], p[7], p[5], p[6], p[8], p[7], p[8], p[9]);
        let com = if m > 0.0 {
            h / m
        } else if h.norm() == 0.0 {
            Vector3::zeros()
        } else {
            return Err(invalid(
                "parameters",
                "zero mass with a non-zero first moment",
            ));
        };
        let inertia = io - (Matrix3::identity() * com.dot(&com) - com * com.transpose()) * m;
        let out = Self {
            mass: m,
            com,
            inertia,
        };
        out.validate("parameters")?;
        Ok(out)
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
