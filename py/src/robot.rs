//! `invdyn.Robot`: a validated `invdyn_dynamics::Model` with its workspace.

use std::path::PathBuf;
use std::sync::Mutex;

use invdyn_dynamics::ik::{IkOptions, IkTarget, inverse_kinematics};
use invdyn_dynamics::kinematics::forward_kinematics_matrix;
use invdyn_dynamics::{
    DynamicsError, Model, Workspace, coriolis_matrix, coriolis_torque, forward_dynamics,
    forward_dynamics_full, gravity_torque, inverse_dynamics, jacobian, mass_matrix,
    mass_matrix_full, rne,
};
use nalgebra::{DMatrix, Isometry3, Matrix3, Rotation3, Translation3, UnitQuaternion, Vector3};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use serde_json::Value;

use crate::convert::{Rows, array, at_row, kwargs_json, out, rows, same_layout, shape_str, vec1};
use crate::error::{OrRaise, lock, raise};

/// A robot model: rigid-body dynamics, kinematics and IK on numpy arrays.
///
/// Every method takes one sample (`q` of shape `(n,)`) or a batch (`(N, n)`, rows are
/// samples) and returns arrays of the matching layout. Robots are immutable: the edits
/// (`with_payload`, `scaled`, `gravity_only`, `without_friction`) return new robots.
#[pyclass(frozen, module = "invdyn", name = "Robot")]
pub struct Robot {
    pub(crate) model: Model,
    ws: Mutex<Workspace>,
}

/// Row-major copy of a matrix.
fn row_major(m: &DMatrix<f64>, out: &mut [f64]) {
    let c = m.ncols();
    for i in 0..m.nrows() {
        for j in 0..c {
            out[i * c + j] = m[(i, j)];
        }
    }
}

/// A 4x4 homogeneous transform (row-major) as an isometry; the rotation part must be a
/// rotation matrix and the last row `[0, 0, 0, 1]`.
fn pose_from_matrix(m: &[f64]) -> Result<Isometry3<f64>, String> {
    if let Some(k) = m.iter().position(|v| !v.is_finite()) {
        return Err(format!(
            "`T[{}, {}]` is not finite ({})",
            k / 4,
            k % 4,
            m[k]
        ));
    }
    let bottom = [m[12], m[13], m[14], m[15] - 1.0];
    if bottom.iter().any(|v| v.abs() > 1e-9) {
        return Err(format!(
            "the last row of `T` must be [0, 0, 0, 1], got [{}, {}, {}, {}]",
            m[12], m[13], m[14], m[15]
        ));
    }
    let r = Matrix3::new(m[0], m[1], m[2], m[4], m[5], m[6], m[8], m[9], m[10]);
    let off = (r.transpose() * r - Matrix3::identity()).abs().max();
    let det = r.determinant();
    if off > 1e-6 || det <= 0.0 {
        return Err(format!(
            "the rotation part of `T` is not a rotation matrix (max |R^T R - I| = {off:e}, det R = {det})"
        ));
    }
    let rot = UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(r));
    Ok(Isometry3::from_parts(
        Translation3::new(m[3], m[7], m[11]),
        rot,
    ))
}

impl Robot {
    pub(crate) fn new(model: Model) -> Self {
        let ws = Workspace::new(&model);
        Self {
            model,
            ws: Mutex::new(ws),
        }
    }

    fn dof(&self) -> usize {
        self.model.dof()
    }

    fn rows(&self, name: &'static str, obj: &Bound<'_, PyAny>) -> PyResult<Rows> {
        rows(name, obj, self.dof())
    }

    /// Runs `f` on every sample of `args` (GIL released), each writing `out_shape` values.
    fn eval<'py, const K: usize, F>(
        &self,
        py: Python<'py>,
        args: [Rows; K],
        out_shape: &[usize],
        mut f: F,
    ) -> PyResult<Bound<'py, PyAny>>
    where
        F: FnMut(&Model, &mut Workspace, [&[f64]; K], &mut [f64]) -> Result<(), DynamicsError>
            + Send,
    {
        let refs: Vec<&Rows> = args.iter().collect();
        let batch = same_layout(&refs)?;
        let n = args[0].len();
        let size: usize = out_shape.iter().product();
        let data = py
            .detach(|| -> Result<Vec<f64>, String> {
                let mut ws = lock(&self.ws);
                let mut data = vec![0.0; n * size];
                for i in 0..n {
                    let x: [&[f64]; K] = std::array::from_fn(|k| args[k].row(i));
                    f(&self.model, &mut ws, x, &mut data[i * size..(i + 1) * size])
                        .map_err(|e| at_row(batch, i, e))?;
                }
                Ok(data)
            })
            .map_err(raise)?;
        out(py, batch, out_shape, data)
    }
}

#[pymethods]
impl Robot {
    /// Loads a shipped robot (`"puma560"`, `"crs_a460"`) or a robot file (`.toml`,
    /// `.json`, `.urdf`). `tip` names the end-effector link of a URDF.
    #[staticmethod]
    #[pyo3(signature = (name_or_path, tip = None))]
    fn load(name_or_path: PathBuf, tip: Option<&str>) -> PyResult<Self> {
        let model = match tip {
            None => {
                let s = name_or_path.to_str().ok_or_else(|| {
                    raise(format!(
                        "path {} is not valid UTF-8",
                        name_or_path.display()
                    ))
                })?;
                Model::load(s).or_raise()?
            }
            Some(tip) => {
                let ext = name_or_path
                    .extension()
                    .and_then(|e| e.to_str())
                    .map(|e| e.to_ascii_lowercase());
                if !matches!(ext.as_deref(), Some("urdf" | "xml")) {
                    return Err(raise(format!(
                        "`tip` applies to URDF files only, not to `{}`",
                        name_or_path.display()
                    )));
                }
                invdyn_dynamics::urdf::from_urdf_file(&name_or_path, Some(tip)).or_raise()?
            }
        };
        Ok(Self::new(model))
    }

    /// Number of joints.
    #[getter(dof)]
    fn py_dof(&self) -> usize {
        self.dof()
    }

    /// Robot name.
    #[getter]
    fn name(&self) -> &str {
        self.model.name()
    }

    /// Named configurations (`qz`, `qr`, ...) as arrays.
    #[getter]
    fn poses<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        for (k, v) in self.model.poses() {
            d.set_item(k, vec1(py, v.clone())?)?;
        }
        Ok(d)
    }

    /// Joint position limits, shape `(n, 2)` (`-inf`, `inf` where unlimited).
    #[getter]
    fn limits<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let data: Vec<f64> = self
            .model
            .limits()
            .flat_map(|l| l.unwrap_or([f64::NEG_INFINITY, f64::INFINITY]))
            .collect();
        out(py, None, &[self.dof(), 2], data)
    }

    /// True for a model edited by `gravity_only()`.
    #[getter]
    fn is_gravity_only(&self) -> bool {
        self.model.is_gravity_only()
    }

    /// Rigid-body inverse dynamics `M(q) qdd + C(q, qd) qd + G(q)` (no armature, no
    /// friction).
    fn rne<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        qd: &Bound<'py, PyAny>,
        qdd: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let args = [
            self.rows("q", q)?,
            self.rows("qd", qd)?,
            self.rows("qdd", qdd)?,
        ];
        self.eval(py, args, &[self.dof()], |m, ws, [q, qd, qdd], o| {
            rne(m, ws, q, qd, qdd, o)
        })
    }

    /// Full inverse dynamics: rigid body plus armature `G^2 J_m qdd` plus friction
    /// (`G(q)` alone for a gravity-only robot).
    fn rne_full<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        qd: &Bound<'py, PyAny>,
        qdd: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let args = [
            self.rows("q", q)?,
            self.rows("qd", qd)?,
            self.rows("qdd", qdd)?,
        ];
        self.eval(py, args, &[self.dof()], |m, ws, [q, qd, qdd], o| {
            inverse_dynamics(m, ws, q, qd, qdd, o)
        })
    }

    /// Joint-space inertia matrix `M(q)`, shape `(n, n)`; `full=True` adds the motor
    /// armature `G^2 J_m` to the diagonal.
    #[pyo3(signature = (q, full = false))]
    fn mass_matrix<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        full: bool,
    ) -> PyResult<Bound<'py, PyAny>> {
        let n = self.dof();
        let mut mat = DMatrix::zeros(n, n);
        self.eval(py, [self.rows("q", q)?], &[n, n], move |m, ws, [q], o| {
            if full {
                mass_matrix_full(m, ws, q, &mut mat)?;
            } else {
                mass_matrix(m, ws, q, &mut mat)?;
            }
            row_major(&mat, o);
            Ok(())
        })
    }

    /// Gravity load `G(q)`.
    fn gravity<'py>(&self, py: Python<'py>, q: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyAny>> {
        self.eval(py, [self.rows("q", q)?], &[self.dof()], |m, ws, [q], o| {
            gravity_torque(m, ws, q, o)
        })
    }

    /// Coriolis and centripetal torque, the vector `C(q, qd) qd`.
    fn coriolis<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        qd: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let args = [self.rows("q", q)?, self.rows("qd", qd)?];
        self.eval(py, args, &[self.dof()], |m, ws, [q, qd], o| {
            coriolis_torque(m, ws, q, qd, o)
        })
    }

    /// The Coriolis matrix `C(q, qd)`, shape `(n, n)` (Christoffel symbols; `C @ qd`
    /// equals `coriolis(q, qd)`).
    fn coriolis_matrix<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        qd: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let n = self.dof();
        let args = [self.rows("q", q)?, self.rows("qd", qd)?];
        let mut mat = DMatrix::zeros(n, n);
        self.eval(py, args, &[n, n], move |m, ws, [q, qd], o| {
            coriolis_matrix(m, ws, q, qd, &mut mat)?;
            row_major(&mat, o);
            Ok(())
        })
    }

    /// Forward dynamics: joint accelerations for the torques `tau`. `full=True` (the
    /// default) is the inverse of `rne_full` (armature and friction), `full=False` of `rne`.
    #[pyo3(signature = (q, qd, tau, full = true))]
    fn forward_dynamics<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        qd: &Bound<'py, PyAny>,
        tau: &Bound<'py, PyAny>,
        full: bool,
    ) -> PyResult<Bound<'py, PyAny>> {
        let args = [
            self.rows("q", q)?,
            self.rows("qd", qd)?,
            self.rows("tau", tau)?,
        ];
        self.eval(py, args, &[self.dof()], move |m, ws, [q, qd, tau], o| {
            if full {
                forward_dynamics_full(m, ws, q, qd, tau, o)
            } else {
                forward_dynamics(m, ws, q, qd, tau, o)
            }
        })
    }

    /// Tool pose in the world as a 4x4 homogeneous transform.
    fn fkine<'py>(&self, py: Python<'py>, q: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyAny>> {
        self.eval(py, [self.rows("q", q)?], &[4, 4], |m, ws, [q], o| {
            let (r, p) = forward_kinematics_matrix(m, ws, q)?;
            for i in 0..3 {
                for j in 0..3 {
                    o[i * 4 + j] = r[(i, j)];
                }
                o[i * 4 + 3] = p[i];
            }
            o[12..16].copy_from_slice(&[0.0, 0.0, 0.0, 1.0]);
            Ok(())
        })
    }

    /// Geometric Jacobian of the tool in the world frame, shape `(6, n)`, rows
    /// `[v; w]`.
    fn jacobian<'py>(&self, py: Python<'py>, q: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyAny>> {
        let n = self.dof();
        let mut mat = DMatrix::zeros(6, n);
        self.eval(py, [self.rows("q", q)?], &[6, n], move |m, ws, [q], o| {
            jacobian(m, ws, q, &mut mat)?;
            row_major(&mat, o);
            Ok(())
        })
    }

    /// Numerical inverse kinematics from the initial guess `q0`. `target` is a 4x4 pose
    /// or a 3-vector (position only), or a batch of them (`(N, 4, 4)`, `(N, 3)`; `q0`
    /// then is one guess for all or `(N, n)`). Keyword options are those of
    /// `IkOptions` (`max_iterations`, `position_tolerance`, `orientation_tolerance`,
    /// `damping`, `max_step`, `respect_limits`). Raises InvdynError if it does not
    /// converge.
    #[pyo3(signature = (target, q0, **options))]
    fn ik<'py>(
        &self,
        py: Python<'py>,
        target: &Bound<'py, PyAny>,
        q0: &Bound<'py, PyAny>,
        options: Option<&Bound<'py, PyDict>>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let n = self.dof();
        let opts: IkOptions = serde_json::from_value(Value::Object(kwargs_json(options)?))
            .map_err(|e| raise(format!("invalid IK option: {e}")))?;
        let t = array("target", target)?;
        let (batch, targets): (Option<usize>, Vec<IkTarget>) = match t.shape.as_slice() {
            [4, 4] => (
                None,
                vec![IkTarget::Pose(pose_from_matrix(&t.data).map_err(raise)?)],
            ),
            [3] => (
                None,
                vec![IkTarget::Position(Vector3::from_row_slice(&t.data))],
            ),
            [k, 4, 4] => {
                let poses = (0..*k)
                    .map(|i| {
                        pose_from_matrix(&t.data[16 * i..16 * (i + 1)])
                            .map(IkTarget::Pose)
                            .map_err(|e| raise(format!("row {i}: {e}")))
                    })
                    .collect::<PyResult<_>>()?;
                (Some(*k), poses)
            }
            [k, 3] => (
                Some(*k),
                t.data
                    .chunks(3)
                    .map(|p| IkTarget::Position(Vector3::from_row_slice(p)))
                    .collect(),
            ),
            s => {
                return Err(raise(format!(
                    "`target` must be a 4x4 pose, a 3-vector, or a batch (N, 4, 4) / (N, 3), got {}",
                    shape_str(s)
                )));
            }
        };
        let q0 = self.rows("q0", q0)?;
        if let (Some(b), Some(k)) = (q0.batch, batch)
            && b != k
        {
            return Err(raise(format!("`target` has {k} rows but `q0` has {b}")));
        }
        if q0.batch.is_some() && batch.is_none() {
            return Err(raise(
                "`q0` is a batch but `target` a single pose or position".to_string(),
            ));
        }
        let data = py
            .detach(|| -> Result<Vec<f64>, String> {
                let mut ws = lock(&self.ws);
                let mut data = vec![0.0; targets.len() * n];
                for (i, tgt) in targets.iter().enumerate() {
                    let guess = if q0.batch.is_some() {
                        q0.row(i)
                    } else {
                        q0.row(0)
                    };
                    inverse_kinematics(
                        &self.model,
                        &mut ws,
                        tgt,
                        guess,
                        &opts,
                        &mut data[i * n..(i + 1) * n],
                    )
                    .map_err(|e| at_row(batch, i, e))?;
                }
                Ok(data)
            })
            .map_err(raise)?;
        out(py, batch, &[n], data)
    }

    /// The robot with a point mass `mass` (kg) at `com` (m, tool frame) attached to the
    /// tool.
    fn with_payload(&self, mass: f64, com: &Bound<'_, PyAny>) -> PyResult<Self> {
        let c = rows("com", com, 3)?;
        if c.batch.is_some() {
            return Err(raise("`com` must have shape (3,)".to_string()));
        }
        let model = self
            .model
            .with_point_payload(mass, Vector3::from_row_slice(&c.data))
            .or_raise()?;
        Ok(Self::new(model))
    }

    /// The robot with every link's inertial parameters multiplied by `factor` (e.g. 1.1
    /// for a +10 % model error).
    fn scaled(&self, factor: f64) -> PyResult<Self> {
        Ok(Self::new(
            self.model.with_inertial_scale(factor).or_raise()?,
        ))
    }

    /// The gravity prior: `rne_full` returns `G(q)` alone; forward dynamics is refused.
    fn gravity_only(&self) -> Self {
        Self::new(self.model.gravity_only())
    }

    /// The robot with viscous and Coulomb friction removed (armature kept).
    fn without_friction(&self) -> Self {
        Self::new(self.model.without_friction())
    }

    fn __repr__(&self) -> String {
        format!(
            "Robot(name={:?}, dof={}{})",
            self.model.name(),
            self.dof(),
            if self.model.is_gravity_only() {
                ", gravity_only=True"
            } else {
                ""
            }
        )
    }
}
