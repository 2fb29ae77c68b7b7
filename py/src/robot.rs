//! `invdyn.Robot`: a validated `invdyn_dynamics::Model` with its workspace.

use std::ffi::CString;
use std::path::PathBuf;
use std::sync::Mutex;

use invdyn_dynamics::ik::{IkOptions, IkTarget, inverse_kinematics};
use invdyn_dynamics::kinematics::forward_kinematics_matrix;
use invdyn_dynamics::robot_file::load_urdf;
use invdyn_dynamics::urdf::from_urdf_str;
use invdyn_dynamics::{
    DynamicsError, Model, Workspace, coriolis_matrix, coriolis_torque, forward_dynamics,
    forward_dynamics_full, gravity_torque, inverse_dynamics, jacobian, mass_matrix,
    mass_matrix_full, rne,
};
use nalgebra::{DMatrix, Isometry3, Matrix3, Rotation3, Translation3, UnitQuaternion, Vector3};
use pyo3::exceptions::PyDeprecationWarning;
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::convert::{
    Rows, array, at_row, flag, kwargs_json, number, opt_string, out, path, rows, same_layout,
    shape_str, string, vec1,
};
use crate::error::{OrRaise, dynamics_error, lock, raise};
use crate::params;

/// A robot model: dynamics, kinematics and IK on numpy arrays.
///
/// Every method takes one sample (`q` of shape `(n,)`) or a batch (`(N, n)`, rows are
/// samples) and returns arrays of the matching layout. The dynamics methods (`rne`,
/// `mass_matrix`, `forward_dynamics`, `gravity`, `coriolis`, `coriolis_vector`) take
/// `model="full"` (the default, as the Robotics Toolbox: rigid body + motor armature +
/// friction) or `model="rigid"` (the rigid body alone, as Pinocchio). Robots are
/// immutable: the edits (`with_payload`, `scaled`, `gravity_only`, `without_friction`)
/// return new robots.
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

/// Which model a dynamics method evaluates: the `model=` keyword of `rne`,
/// `mass_matrix`, `forward_dynamics`, `gravity`, `coriolis` and `coriolis_vector`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Which {
    /// `"full"` (the default): rigid body + armature `G^2 J_m` + friction (2.26).
    Full,
    /// `"rigid"`: the rigid body alone (2.23).
    Rigid,
}

impl Which {
    /// The model named by `model`, or by the deprecated `full=` (with a
    /// `DeprecationWarning`); `"full"` when neither is given.
    fn parse(
        py: Python<'_>,
        method: &str,
        model: Option<&Bound<'_, PyAny>>,
        full: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<Self> {
        let model = opt_string("model", model, "\"full\" or \"rigid\"")?;
        let full = full
            .filter(|f| !f.is_none())
            .map(|f| flag("full", f))
            .transpose()?;
        match (model.as_deref(), full) {
            (Some(_), Some(_)) => Err(raise(format!(
                "Robot.{method}: pass `model=` alone (`full=` is deprecated)"
            ))),
            (None, Some(full)) => {
                let now = if full { "full" } else { "rigid" };
                deprecated(
                    py,
                    &format!(
                        "Robot.{method}(full={}) is deprecated: use model=\"{now}\"",
                        if full { "True" } else { "False" }
                    ),
                )?;
                Ok(if full { Self::Full } else { Self::Rigid })
            }
            (None | Some("full"), None) => Ok(Self::Full),
            (Some("rigid"), None) => Ok(Self::Rigid),
            (Some(other), None) => Err(raise(format!(
                "Robot.{method}: `model` must be \"full\" (rigid body + armature + \
                 friction) or \"rigid\", got {other:?}"
            ))),
        }
    }
}

/// Emits a `DeprecationWarning` with `msg`, pointing at the caller's line.
fn deprecated(py: Python<'_>, msg: &str) -> PyResult<()> {
    let msg = CString::new(msg).map_err(|e| raise(e.to_string()))?;
    PyErr::warn(py, &py.get_type::<PyDeprecationWarning>(), &msg, 1)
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
    /// Loads a shipped robot (`"puma560"`, `"crs_a460"`), the shipped URDF
    /// `"puma560.urdf"` (unless a file of that name exists) or a robot file (`.toml`,
    /// `.json`, `.urdf`/`.xml`). `tip` names the end-effector link of a URDF. A path that
    /// names no file raises `InvdynFileNotFoundError` (a `FileNotFoundError` and an
    /// `InvdynError`) with the path as `filename`.
    #[staticmethod]
    #[pyo3(signature = (name_or_path, tip = None))]
    fn load(
        py: Python<'_>,
        name_or_path: &Bound<'_, PyAny>,
        tip: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<Self> {
        let name_or_path: PathBuf = path(
            "name_or_path",
            name_or_path,
            "a shipped robot's name (see `invdyn robots`) or a path (str or os.PathLike)",
        )?;
        let tip = opt_string("tip", tip, "the end-effector link's name (str) or None")?;
        let tip = tip.as_deref();
        let s = name_or_path.to_str().ok_or_else(|| {
            raise(format!(
                "path {} is not valid UTF-8",
                name_or_path.display()
            ))
        })?;
        let loaded = match tip {
            None => Model::load(s),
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
                load_urdf(s, Some(tip))
            }
        };
        Ok(Self::new(loaded.map_err(|e| dynamics_error(py, e))?))
    }

    /// A robot from URDF text (the chain to `tip`, the end-effector link; without it the
    /// last link of the single moving branch).
    #[staticmethod]
    #[pyo3(signature = (text, tip = None))]
    fn from_urdf_string(text: &Bound<'_, PyAny>, tip: Option<&Bound<'_, PyAny>>) -> PyResult<Self> {
        let text = string("text", text, "the URDF text (str)")?;
        let tip = opt_string("tip", tip, "the end-effector link's name (str) or None")?;
        Ok(Self::new(from_urdf_str(&text, tip.as_deref()).or_raise()?))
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

    /// Inverse dynamics: the joint torques for the motion `(q, qd, qdd)`.
    ///
    /// `model="full"` (the default, as the Robotics Toolbox's `rne`): rigid body
    /// `M(q) qdd + C(q, qd) qd + G(q)` plus armature `G^2 J_m qdd` plus the torque that
    /// overcomes friction (`G(q)` alone for a `gravity_only()` robot).
    /// `model="rigid"`: the rigid body alone (Pinocchio's `rnea`). `full=` is deprecated.
    #[pyo3(
        signature = (q, qd, qdd, *, model = None, full = None),
        text_signature = "(self, q, qd, qdd, *, model='full', full=None)"
    )]
    fn rne<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        qd: &Bound<'py, PyAny>,
        qdd: &Bound<'py, PyAny>,
        model: Option<&Bound<'py, PyAny>>,
        full: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let which = Which::parse(py, "rne", model, full)?;
        let args = [
            self.rows("q", q)?,
            self.rows("qd", qd)?,
            self.rows("qdd", qdd)?,
        ];
        self.eval(
            py,
            args,
            &[self.dof()],
            move |m, ws, [q, qd, qdd], o| match which {
                Which::Full => inverse_dynamics(m, ws, q, qd, qdd, o),
                Which::Rigid => rne(m, ws, q, qd, qdd, o),
            },
        )
    }

    /// Deprecated: `rne(q, qd, qdd)` (the default `model="full"`) is the same.
    fn rne_full<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        qd: &Bound<'py, PyAny>,
        qdd: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyAny>> {
        deprecated(
            py,
            "Robot.rne_full() is deprecated: use Robot.rne() (model=\"full\" is the default)",
        )?;
        self.rne(py, q, qd, qdd, None, None)
    }

    /// Joint-space inertia matrix, shape `(n, n)` (`(N, n, n)` for a batch).
    ///
    /// `model="full"` (the default, as the Robotics Toolbox's `inertia`): `M(q)` plus
    /// the motor armature `G^2 J_m` on the diagonal (friction does not enter a mass
    /// matrix). `model="rigid"`: `M(q)` of the rigid body alone (Pinocchio's `crba`).
    /// `full=` is deprecated.
    #[pyo3(
        signature = (q, *, model = None, full = None),
        text_signature = "(self, q, *, model='full', full=None)"
    )]
    fn mass_matrix<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        model: Option<&Bound<'py, PyAny>>,
        full: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let which = Which::parse(py, "mass_matrix", model, full)?;
        let n = self.dof();
        let mut mat = DMatrix::zeros(n, n);
        self.eval(py, [self.rows("q", q)?], &[n, n], move |m, ws, [q], o| {
            match which {
                Which::Full => mass_matrix_full(m, ws, q, &mut mat)?,
                Which::Rigid => mass_matrix(m, ws, q, &mut mat)?,
            }
            row_major(&mat, o);
            Ok(())
        })
    }

    /// Gravity load `G(q)`, the torque that holds the arm still (the Robotics Toolbox's
    /// `gravload`). `model` is accepted for uniformity: armature and friction vanish at
    /// rest, so `"full"` and `"rigid"` give the same `G(q)`.
    #[pyo3(
        signature = (q, *, model = None),
        text_signature = "(self, q, *, model='full')"
    )]
    fn gravity<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        model: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, PyAny>> {
        Which::parse(py, "gravity", model, None)?;
        self.eval(py, [self.rows("q", q)?], &[self.dof()], |m, ws, [q], o| {
            gravity_torque(m, ws, q, o)
        })
    }

    /// The Coriolis matrix `C(q, qd)`, shape `(n, n)` (`(N, n, n)` for a batch), as the
    /// Robotics Toolbox's `coriolis`: Christoffel symbols of the first kind, so that
    /// `C @ qd` is `coriolis_vector(q, qd)` and `dM/dt - 2 C` is skew symmetric. `model`
    /// is accepted for uniformity: armature and friction add nothing to `C`.
    #[pyo3(
        signature = (q, qd, *, model = None),
        text_signature = "(self, q, qd, *, model='full')"
    )]
    fn coriolis<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        qd: &Bound<'py, PyAny>,
        model: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, PyAny>> {
        Which::parse(py, "coriolis", model, None)?;
        let n = self.dof();
        let args = [self.rows("q", q)?, self.rows("qd", qd)?];
        let mut mat = DMatrix::zeros(n, n);
        self.eval(py, args, &[n, n], move |m, ws, [q, qd], o| {
            coriolis_matrix(m, ws, q, qd, &mut mat)?;
            row_major(&mat, o);
            Ok(())
        })
    }

    /// The Coriolis and centripetal torque, the vector `C(q, qd) qd` (one RNE pass;
    /// Pinocchio's `nonLinearEffects` minus `computeGeneralizedGravity`). `model` as for
    /// `coriolis`.
    #[pyo3(
        signature = (q, qd, *, model = None),
        text_signature = "(self, q, qd, *, model='full')"
    )]
    fn coriolis_vector<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        qd: &Bound<'py, PyAny>,
        model: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, PyAny>> {
        Which::parse(py, "coriolis_vector", model, None)?;
        let args = [self.rows("q", q)?, self.rows("qd", qd)?];
        self.eval(py, args, &[self.dof()], |m, ws, [q, qd], o| {
            coriolis_torque(m, ws, q, qd, o)
        })
    }

    /// Deprecated: `coriolis(q, qd)` now returns the matrix.
    fn coriolis_matrix<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        qd: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyAny>> {
        deprecated(
            py,
            "Robot.coriolis_matrix() is deprecated: Robot.coriolis() returns the matrix \
             (and Robot.coriolis_vector() the vector C(q, qd) qd)",
        )?;
        self.coriolis(py, q, qd, None)
    }

    /// Forward dynamics: the joint accelerations for the torques `tau`, the inverse of
    /// `rne` with the same `model`. `model="full"` (the default, as the Robotics
    /// Toolbox's `accel`): armature in the mass matrix and friction opposing the motion
    /// (refused for a `gravity_only()` robot). `model="rigid"`: the rigid body alone
    /// (Pinocchio's `aba`). `full=` is deprecated.
    #[pyo3(
        signature = (q, qd, tau, *, model = None, full = None),
        text_signature = "(self, q, qd, tau, *, model='full', full=None)"
    )]
    fn forward_dynamics<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        qd: &Bound<'py, PyAny>,
        tau: &Bound<'py, PyAny>,
        model: Option<&Bound<'py, PyAny>>,
        full: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let which = Which::parse(py, "forward_dynamics", model, full)?;
        let args = [
            self.rows("q", q)?,
            self.rows("qd", qd)?,
            self.rows("tau", tau)?,
        ];
        self.eval(
            py,
            args,
            &[self.dof()],
            move |m, ws, [q, qd, tau], o| match which {
                Which::Full => forward_dynamics_full(m, ws, q, qd, tau, o),
                Which::Rigid => forward_dynamics(m, ws, q, qd, tau, o),
            },
        )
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
        let opts: IkOptions = params::parse("IK", params::IK_KEYS, kwargs_json(options)?)?;
        let t = array(
            "target",
            target,
            "a 4x4 pose, a 3-vector (position), or a batch of them (N, 4, 4) / (N, 3)",
        )?;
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
    fn with_payload(&self, mass: &Bound<'_, PyAny>, com: &Bound<'_, PyAny>) -> PyResult<Self> {
        let mass = number("mass", mass, "a number (kg)")?;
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
    fn scaled(&self, factor: &Bound<'_, PyAny>) -> PyResult<Self> {
        let factor = number("factor", factor, "a number (1.1 for +10 %)")?;
        Ok(Self::new(
            self.model.with_inertial_scale(factor).or_raise()?,
        ))
    }

    /// The gravity prior: `rne` (`model="full"`) returns `G(q)` alone; full forward
    /// dynamics is refused.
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
