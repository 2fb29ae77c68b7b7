//! Preallocated scratch memory for every algorithm (the "Data" half of the
//! Model/Workspace split, as Pinocchio's `Data`).
//!
//! A [`Workspace`] is sized for one model at construction; afterwards no algorithm of
//! this crate allocates. Passing a workspace built for a model with another number of
//! joints is an error, not a panic.

use nalgebra::{DMatrix, DVector, Matrix3, Vector3};

use crate::error::{DynamicsError, Result};
use crate::model::Model;

/// Scratch buffers for the recursive algorithms of one model.
#[derive(Debug, Clone)]
pub struct Workspace {
    pub(crate) n: usize,
    /// Rotation of body i in body i-1 (current q).
    pub(crate) rot: Vec<Matrix3<f64>>,
    /// Origin of body i in body i-1 (current q).
    pub(crate) pos: Vec<Vector3<f64>>,
    /// Angular velocity, angular acceleration, linear acceleration of body origins.
    pub(crate) w: Vec<Vector3<f64>>,
    pub(crate) wd: Vec<Vector3<f64>>,
    pub(crate) vd: Vec<Vector3<f64>>,
    /// Force and moment at body origins (backward pass).
    pub(crate) f: Vec<Vector3<f64>>,
    pub(crate) m: Vec<Vector3<f64>>,
    /// Composite-body inertia (mass, first moment, inertia about origin) for CRBA.
    pub(crate) c_mass: Vec<f64>,
    pub(crate) c_h: Vec<Vector3<f64>>,
    pub(crate) c_io: Vec<Matrix3<f64>>,
    /// World rotation and origin of each body frame.
    pub(crate) world_rot: Vec<Matrix3<f64>>,
    pub(crate) world_pos: Vec<Vector3<f64>>,
    /// Joint-space scratch vectors.
    pub(crate) tmp_a: DVector<f64>,
    pub(crate) tmp_b: DVector<f64>,
    pub(crate) tmp_c: DVector<f64>,
    pub(crate) zeros: DVector<f64>,
    /// Joint-space inertia matrix scratch (and its Cholesky factor).
    pub(crate) mass: DMatrix<f64>,
    /// 6 x n scratch for Jacobians, and 6-vector scratch for IK.
    pub(crate) jac: DMatrix<f64>,
    /// n x n and 6 x 6 scratch for damped least squares.
    pub(crate) jjt: DMatrix<f64>,
    pub(crate) err6: DVector<f64>,
    pub(crate) sol6: DVector<f64>,
    pub(crate) q_ik: DVector<f64>,
    /// 6 x (10 n) wrench-regressor scratch.
    pub(crate) wrench_reg: DMatrix<f64>,
}

impl Workspace {
    /// Allocates every buffer the algorithms need for `model`.
    pub fn new(model: &Model) -> Self {
        let n = model.dof();
        let v3 = || vec![Vector3::zeros(); n];
        let m3 = || vec![Matrix3::zeros(); n];
        Self {
            n,
            rot: m3(),
            pos: v3(),
            w: v3(),
            wd: v3(),
            vd: v3(),
            f: v3(),
            m: v3(),
            c_mass: vec![0.0; n],
            c_h: v3(),
            c_io: m3(),
            world_rot: m3(),
            world_pos: v3(),
            tmp_a: DVector::zeros(n),
            tmp_b: DVector::zeros(n),
            tmp_c: DVector::zeros(n),
            zeros: DVector::zeros(n),
            mass: DMatrix::zeros(n, n),
            jac: DMatrix::zeros(6, n),
            jjt: DMatrix::zeros(6, 6),
            err6: DVector::zeros(6),
            sol6: DVector::zeros(6),
            q_ik: DVector::zeros(n),
            wrench_reg: DMatrix::zeros(6, 10 * n),
        }
    }

    /// Number of joints this workspace was sized for.
    pub fn dof(&self) -> usize {
        self.n
    }

    #[inline]
    pub(crate) fn check(&self, model: &Model) -> Result<()> {
        if self.n != model.dof() {
            return Err(DynamicsError::WorkspaceMismatch {
                got: self.n,
                expected: model.dof(),
            });
        }
        Ok(())
    }
}
