//! The learners: `invdyn.Lwpr` (crates/lwpr) and `invdyn.Sogp`, `invdyn.Spgp`,
//! `invdyn.Gpr` (crates/sogp), with a `Robot` as optional prior (the
//! `invdyn_controller::RbdPrior` on inputs `x = [q, qd, qdd]`).
//!
//! Each model sits behind a mutex that is locked only with the GIL released, so
//! concurrent Python threads take turns instead of deadlocking.

use std::sync::{Arc, Mutex};

use invdyn_controller::{Output, RbdPrior, gp_prior, lwpr_prior};
use invdyn_lwpr::{Lwpr, LwprConfig};
use invdyn_sogp::{GpConfig, Gpr, LearnStatus, Sogp, Spgp};
use nalgebra::DMatrix;
use pyo3::prelude::*;
use pyo3::types::PyDict;
use serde_json::{Map, Value};

use crate::convert::{
    Rows, at_row, batch, dim, flag, kwargs_json, opt_string, out, path, rows, same_layout, string,
    to_py, type_name,
};
use crate::error::{OrRaise, lock, raise, read_text, type_error};
use crate::params;
use crate::robot::Robot;

/// The rigid-body model of `robot` as a prior of a learner with `n_in` inputs and `n_out`
/// outputs (`x = [q, qd, qdd]`, outputs torques or, for `"voltage"`, motor voltages).
fn rbd_prior(robot: &Robot, output: &str, n_in: usize, n_out: usize) -> PyResult<Arc<RbdPrior>> {
    let out = match output {
        "torque" => Output::Torque,
        "voltage" => Output::Voltage,
        o => {
            return Err(raise(format!(
                "`prior_output` must be \"torque\" or \"voltage\", got {o:?}"
            )));
        }
    };
    let n = robot.model.dof();
    if n_in != 3 * n || n_out != n {
        return Err(raise(format!(
            "a prior from the {n}-joint robot `{}` maps x = [q, qd, qdd] ({} inputs) to {n} \
             outputs, but the learner has n_in = {n_in}, n_out = {n_out}",
            robot.model.name(),
            3 * n
        )));
    }
    RbdPrior::new(robot.model.clone(), out).or_raise()
}

/// The arguments `prior` (a `Robot` or `None`) and `prior_output` (named `output_name`;
/// `"torque"`, `"voltage"`, or `None` for `"torque"`) as given from Python.
struct PriorArgs<'py> {
    robot: Option<PyRef<'py, Robot>>,
    output: String,
}

impl<'py> PriorArgs<'py> {
    fn new(
        prior: Option<&Bound<'py, PyAny>>,
        output: Option<&Bound<'py, PyAny>>,
        output_name: &str,
    ) -> PyResult<Self> {
        let robot = match prior.filter(|p| !p.is_none()) {
            None => None,
            Some(p) => Some(p.extract::<PyRef<'py, Robot>>().map_err(|_| {
                type_error(format!(
                    "`prior` must be an invdyn.Robot or None, got {}",
                    type_name(p)
                ))
            })?),
        };
        let output = opt_string(output_name, output, "\"torque\" or \"voltage\"")?
            .unwrap_or_else(|| "torque".into());
        Ok(Self { robot, output })
    }

    /// The prior for a learner of `n_in` inputs and `n_out` outputs ([`rbd_prior`]).
    fn make(&self, n_in: usize, n_out: usize) -> PyResult<Option<Arc<RbdPrior>>> {
        self.robot
            .as_deref()
            .map(|r| rbd_prior(r, &self.output, n_in, n_out))
            .transpose()
    }
}

/// The text of a saved model at `path` (a `str` or `os.PathLike`).
fn model_text(py: Python<'_>, what: &str, p: &Bound<'_, PyAny>) -> PyResult<String> {
    let p = path("path", p, "a path (str or os.PathLike)")?;
    read_text(py, what, &p)
}

/// Samples `x` (width `n_in`) and targets `y` (width `n_out`) in the same layout, finite.
fn samples(
    x: &Bound<'_, PyAny>,
    y: &Bound<'_, PyAny>,
    n_in: usize,
    n_out: usize,
) -> PyResult<(Rows, Rows)> {
    let (x, y) = (rows("x", x, n_in)?, rows("y", y, n_out)?);
    same_layout(&[&x, &y])?;
    if x.batch.is_some() {
        x.check_finite()?;
        y.check_finite()?;
    }
    Ok((x, y))
}

/// A batch `(N, n_in)`, `(N, n_out)` as matrices, for `fit`.
fn matrices(
    x: &Bound<'_, PyAny>,
    y: &Bound<'_, PyAny>,
    n_in: usize,
    n_out: usize,
) -> PyResult<(DMatrix<f64>, DMatrix<f64>)> {
    let (x, y) = (batch("x", x, n_in)?, batch("y", y, n_out)?);
    same_layout(&[&x, &y])?;
    x.check_finite()?;
    y.check_finite()?;
    let n = x.len();
    Ok((
        DMatrix::from_row_slice(n, n_in, &x.data),
        DMatrix::from_row_slice(n, n_out, &y.data),
    ))
}

/// Runs `f` on each sample with the GIL released, writing `widths[k]` values into the
/// `k`-th output; returns the outputs as arrays of the input's layout.
fn per_sample<'py, T: Send, const K: usize>(
    py: Python<'py>,
    model: &Mutex<T>,
    x: &Rows,
    widths: [usize; K],
    f: impl Fn(&mut T, &[f64], &mut [&mut [f64]; K]) -> Result<(), String> + Sync,
) -> PyResult<[Bound<'py, PyAny>; K]> {
    let n = x.len();
    let data = py
        .detach(|| -> Result<[Vec<f64>; K], String> {
            let mut m = lock(model);
            let mut data = widths.map(|w| vec![0.0; n * w]);
            for i in 0..n {
                let mut k = 0;
                let mut outs = data.each_mut().map(|d| {
                    let w = widths[k];
                    k += 1;
                    &mut d[i * w..(i + 1) * w]
                });
                f(&mut m, x.row(i), &mut outs).map_err(|e| at_row(x.batch, i, e))?;
            }
            Ok(data)
        })
        .map_err(raise)?;
    let arrays = data
        .into_iter()
        .zip(widths)
        .map(|(d, w)| out(py, x.batch, &[w], d))
        .collect::<PyResult<Vec<_>>>()?;
    arrays
        .try_into()
        .map_err(|_| raise("internal error: wrong number of outputs"))
}

/// Learns every sample of `x`, `y` with the GIL released.
fn learn<T: Send>(
    py: Python<'_>,
    model: &Mutex<T>,
    x: &Rows,
    y: &Rows,
    f: impl Fn(&mut T, &[f64], &[f64]) -> Result<(), String> + Sync,
) -> PyResult<()> {
    py.detach(|| -> Result<(), String> {
        let mut m = lock(model);
        for i in 0..x.len() {
            f(&mut m, x.row(i), y.row(i)).map_err(|e| at_row(x.batch, i, e))?;
        }
        Ok(())
    })
    .map_err(raise)
}

fn lwpr_config(params: Map<String, Value>) -> PyResult<LwprConfig> {
    params::parse("LWPR", params::LWPR_KEYS, params)
}

/// Population standard deviation of every column of `r` (the `"std"` of `norm_in` /
/// `norm_out`, as `invdyn fit` computes it).
fn column_std(r: &Rows) -> Vec<f64> {
    let n = r.len() as f64;
    (0..r.width)
        .map(|j| {
            let mean = (0..r.len()).map(|i| r.row(i)[j]).sum::<f64>() / n;
            ((0..r.len())
                .map(|i| (r.row(i)[j] - mean).powi(2))
                .sum::<f64>()
                / n)
                .sqrt()
        })
        .collect()
}

/// An LWPR model and, while `norm_in` / `norm_out` = `"std"` waits for data, the
/// configuration as given.
struct LwprState {
    /// The model; while `pending`, an empty stand-in built with factor 1 in place of
    /// `"std"` (so that every other parameter was validated at construction).
    model: Lwpr,
    /// The configuration with `"std"`, until the first batch resolves it.
    pending: Option<LwprConfig>,
    /// The prior attached (kept to attach it again to the resolved model).
    prior: Option<Arc<RbdPrior>>,
}

impl LwprState {
    fn attach(&mut self, prior: Option<Arc<RbdPrior>>) {
        match &prior {
            Some(p) => self.model.set_shared_prior(lwpr_prior(p)),
            None => self.model.clear_prior(),
        }
        self.prior = prior;
    }

    /// The error of a call that needs the normalisation before it is resolved.
    fn pending_error(&self, what: &str) -> String {
        format!(
            "{what}: `norm_in` / `norm_out` = \"std\" is computed from the data of the first \
             batch, and none has been learned yet: call fit(x, y) or update(x, y) with a \
             batch of at least 2 samples (shapes (N, {}), (N, {})) first, or give the \
             normalisation as numbers",
            self.model.n_in(),
            self.model.n_out()
        )
    }

    /// Resolves a pending `"std"` from the batch `x`, `y` (at least 2 rows): the model
    /// is rebuilt with the columns' standard deviations (a constant column gets 1).
    fn resolve(&mut self, x: &Rows, y: &Rows) -> Result<(), String> {
        let Some(cfg) = &self.pending else {
            return Ok(());
        };
        if x.batch.is_none_or(|n| n < 2) {
            return Err(self.pending_error(&format!(
                "cannot learn {} sample{} before the normalisation is known",
                x.len(),
                if x.len() == 1 { "" } else { "s" }
            )));
        }
        let mut cfg = cfg.clone();
        cfg.resolve_std(&column_std(x), &column_std(y));
        let (n_in, n_out) = (self.model.n_in(), self.model.n_out());
        self.model = Lwpr::new(cfg, n_in, n_out).map_err(|e| e.to_string())?;
        self.pending = None;
        let prior = self.prior.take();
        self.attach(prior);
        Ok(())
    }

    /// Learns every row in order (after resolving a pending normalisation).
    fn learn(&mut self, x: &Rows, y: &Rows) -> Result<(), String> {
        self.resolve(x, y)?;
        for i in 0..x.len() {
            self.model
                .update(x.row(i), y.row(i))
                .map_err(|e| at_row(x.batch, i, e.to_string()))?;
        }
        Ok(())
    }
}

/// Locally Weighted Projection Regression (crates/lwpr): one model per output,
/// receptive fields created on demand up to `max_rfs` (default 2000 per output;
/// `stats()` says whether it was reached).
///
/// Parameters are the reference library's names (`init_D`, `init_alpha`, `w_gen`,
/// `w_prune`, `penalty`, `diag_only`, `meta`, `meta_rate`, `update_D`, `init_lambda`,
/// `final_lambda`, `tau_lambda`, `init_S2`, `add_threshold`, `kernel`, `norm_in`,
/// `norm_out`) plus `cutoff`, `max_rfs`, `max_projections`, `pool_full`,
/// `prior_weight`, `prior_tol` and `outlier_gate` (off by default: refuse and count a
/// sample whose residual exceeds that many confidences). Sizes are checked against the
/// crate's limits before anything is allocated; a sample that is not finite, too large,
/// or would make the model non-finite raises `InvdynError` and leaves the model unchanged.
///
/// `norm_in="std"` / `norm_out="std"`: the factors are the population standard
/// deviations of the columns of the first batch the model learns (`fit(x, y)`, or
/// `update(x, y)` with a batch of at least 2 rows; a constant column gets 1); `config`
/// shows them from then on. Until then `update` with a single sample, `query`, `save`
/// and `to_json` raise `InvdynError` saying so, and `predict` answers as an empty
/// model (zeros, or the prior).
#[pyclass(frozen, module = "invdyn", name = "Lwpr")]
pub struct PyLwpr {
    inner: Mutex<LwprState>,
}

impl PyLwpr {
    fn wrap(m: Lwpr, pending: Option<LwprConfig>, prior: &PriorArgs<'_>) -> PyResult<Self> {
        let p = prior.make(m.n_in(), m.n_out())?;
        let mut state = LwprState {
            model: m,
            pending,
            prior: None,
        };
        state.attach(p);
        Ok(Self {
            inner: Mutex::new(state),
        })
    }

    fn with<R: Send>(&self, py: Python<'_>, f: impl FnOnce(&mut LwprState) -> R + Send) -> R {
        py.detach(|| f(&mut lock(&self.inner)))
    }

    /// The model of a ready state, or the pending error for `what`.
    fn ready<R: Send>(
        &self,
        py: Python<'_>,
        what: &str,
        f: impl FnOnce(&mut Lwpr) -> R + Send,
    ) -> PyResult<R> {
        self.with(py, |s| {
            if s.pending.is_some() {
                Err(s.pending_error(what))
            } else {
                Ok(f(&mut s.model))
            }
        })
        .map_err(raise)
    }
}

#[pymethods]
impl PyLwpr {
    #[new]
    #[pyo3(
        signature = (n_in, n_out, *, prior = None, prior_output = None, **params),
        text_signature = "(n_in, n_out, *, prior=None, prior_output='torque', **params)"
    )]
    fn new(
        n_in: &Bound<'_, PyAny>,
        n_out: &Bound<'_, PyAny>,
        prior: Option<&Bound<'_, PyAny>>,
        prior_output: Option<&Bound<'_, PyAny>>,
        params: Option<&Bound<'_, PyDict>>,
    ) -> PyResult<Self> {
        let (n_in, n_out) = (dim("n_in", n_in)?, dim("n_out", n_out)?);
        let prior = PriorArgs::new(prior, prior_output, "prior_output")?;
        let config = lwpr_config(kwargs_json(params)?)?;
        let (stand_in, pending) = if config.needs_std() {
            // validate everything else now: factor 1 in place of "std"
            let mut c = config.clone();
            c.resolve_std(&vec![1.0; n_in], &vec![1.0; n_out]);
            (c, Some(config))
        } else {
            (config, None)
        };
        let m = Lwpr::new(stand_in, n_in, n_out).or_raise()?;
        Self::wrap(m, pending, &prior)
    }

    /// Learns one sample (`x` of shape `(n_in,)`, `y` of `(n_out,)`) or a batch
    /// (`(N, n_in)`, `(N, n_out)`), in order. With `norm_in` / `norm_out` = `"std"` not
    /// yet resolved, the batch (at least 2 rows) resolves it first.
    fn update(&self, py: Python<'_>, x: &Bound<'_, PyAny>, y: &Bound<'_, PyAny>) -> PyResult<()> {
        let (n_in, n_out) = self.with(py, |s| (s.model.n_in(), s.model.n_out()));
        let (x, y) = samples(x, y, n_in, n_out)?;
        self.with(py, |s| s.learn(&x, &y)).map_err(raise)
    }

    /// Learns a batch `(N, n_in)`, `(N, n_out)` in order (one pass; call again for
    /// more passes). A pending `norm_in` / `norm_out` = `"std"` is resolved from this
    /// batch first (it needs at least 2 rows).
    fn fit(&self, py: Python<'_>, x: &Bound<'_, PyAny>, y: &Bound<'_, PyAny>) -> PyResult<()> {
        let (n_in, n_out) = self.with(py, |s| (s.model.n_in(), s.model.n_out()));
        let (x, y) = (batch("x", x, n_in)?, batch("y", y, n_out)?);
        same_layout(&[&x, &y])?;
        x.check_finite()?;
        y.check_finite()?;
        self.with(py, |s| s.learn(&x, &y)).map_err(raise)
    }

    /// Predicts at one input or a batch: `(mean, confidence)`, the confidence a
    /// standard deviation (infinite where no trusted receptive field is active). With a
    /// prior, outputs that no receptive field covers predict the prior.
    fn predict<'py>(
        &self,
        py: Python<'py>,
        x: &Bound<'py, PyAny>,
    ) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyAny>)> {
        let (n_in, n_out) = self.with(py, |s| (s.model.n_in(), s.model.n_out()));
        let x = rows("x", x, n_in)?;
        let [mean, conf, _max_w] =
            per_sample(py, &self.inner, &x, [n_out; 3], |s, x, [y, c, w]| {
                s.model
                    .predict_with_confidence(x, y, c, w)
                    .map_err(|e| e.to_string())
            })?;
        Ok((mean, conf))
    }

    /// Thesis Algorithm 4: where no receptive field covers `x`, one is created there
    /// from the prior's first-order expansion (nothing without a prior); then predicts.
    /// Returns the mean.
    fn query<'py>(&self, py: Python<'py>, x: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyAny>> {
        let (n_in, n_out) = self.ready(py, "query", |m| (m.n_in(), m.n_out()))?;
        let x = rows("x", x, n_in)?;
        let [mean] = per_sample(py, &self.inner, &x, [n_out], |s, x, [y]| {
            s.model.query(x, y).map(|_| ()).map_err(|e| e.to_string())
        })?;
        Ok(mean)
    }

    /// Attaches a Robot as prior (or removes the prior with `None`).
    #[pyo3(
        signature = (prior, output = None),
        text_signature = "(self, prior, output='torque')"
    )]
    fn set_prior(
        &self,
        py: Python<'_>,
        prior: Option<&Bound<'_, PyAny>>,
        output: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<()> {
        let prior = PriorArgs::new(prior, output, "output")?;
        let (n_in, n_out) = self.with(py, |s| (s.model.n_in(), s.model.n_out()));
        let p = prior.make(n_in, n_out)?;
        self.with(py, |s| s.attach(p));
        Ok(())
    }

    /// Whether a prior is attached.
    #[getter]
    fn has_prior(&self, py: Python<'_>) -> bool {
        self.with(py, |s| s.model.has_prior())
    }

    /// Number of inputs.
    #[getter]
    fn n_in(&self, py: Python<'_>) -> usize {
        self.with(py, |s| s.model.n_in())
    }

    /// Number of outputs.
    #[getter]
    fn n_out(&self, py: Python<'_>) -> usize {
        self.with(py, |s| s.model.n_out())
    }

    /// Training samples seen.
    #[getter]
    fn n_data(&self, py: Python<'_>) -> u64 {
        self.with(py, |s| s.model.n_data())
    }

    /// Receptive fields per output.
    #[getter]
    fn num_rfs(&self, py: Python<'_>) -> Vec<usize> {
        self.with(py, |s| s.model.rfs_per_output())
    }

    /// The configuration (reference names) as a dict; `norm_in` / `norm_out` read
    /// `"std"` until the first batch resolves them, then the factors.
    #[getter]
    fn config<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let c = self.with(py, |s| {
            s.pending
                .clone()
                .unwrap_or_else(|| s.model.config().clone())
        });
        to_py(py, &c)
    }

    /// Statistics: samples seen, capacities and whether they were reached
    /// (`capacity_reached`, `capacity_misses`), per output the receptive fields created,
    /// pruned, refused or replaced at full capacity, projections.
    fn stats<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let s = self.with(py, |s| s.model.stats());
        to_py(py, &s)
    }

    /// Saves the model as JSON (the prior is not saved).
    fn save(&self, py: Python<'_>, path: &Bound<'_, PyAny>) -> PyResult<()> {
        let path = crate::convert::path("path", path, "a path (str or os.PathLike)")?;
        self.ready(py, "save", |m| m.save(&path))?.or_raise()
    }

    /// The model as a JSON string.
    fn to_json(&self, py: Python<'_>) -> PyResult<String> {
        self.ready(py, "to_json", |m| m.to_json())?.or_raise()
    }

    /// Loads a model saved by `save`; attach the prior again with `prior=`.
    #[staticmethod]
    #[pyo3(
        signature = (path, *, prior = None, prior_output = None),
        text_signature = "(path, *, prior=None, prior_output='torque')"
    )]
    fn load(
        py: Python<'_>,
        path: &Bound<'_, PyAny>,
        prior: Option<&Bound<'_, PyAny>>,
        prior_output: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<Self> {
        let prior = PriorArgs::new(prior, prior_output, "prior_output")?;
        let m = Lwpr::from_json(&model_text(py, "LWPR model", path)?).or_raise()?;
        Self::wrap(m, None, &prior)
    }

    /// A model from `to_json` text.
    #[staticmethod]
    #[pyo3(
        signature = (text, *, prior = None, prior_output = None),
        text_signature = "(text, *, prior=None, prior_output='torque')"
    )]
    fn from_json(
        text: &Bound<'_, PyAny>,
        prior: Option<&Bound<'_, PyAny>>,
        prior_output: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<Self> {
        let text = string("text", text, "a model's JSON text (str)")?;
        let prior = PriorArgs::new(prior, prior_output, "prior_output")?;
        let m = Lwpr::from_json(&text).or_raise()?;
        Self::wrap(m, None, &prior)
    }

    fn __repr__(&self, py: Python<'_>) -> String {
        self.with(py, |s| {
            let m = &s.model;
            format!(
                "Lwpr(n_in={}, n_out={}, num_rfs={:?}, n_data={}{}{})",
                m.n_in(),
                m.n_out(),
                m.rfs_per_output(),
                m.n_data(),
                if m.has_prior() { ", prior=True" } else { "" },
                if s.pending.is_some() {
                    ", norm=\"std\" pending"
                } else {
                    ""
                }
            )
        })
    }
}

fn gp_config(params: Map<String, Value>) -> PyResult<GpConfig> {
    params::parse("GP", params::GP_KEYS, params)
}

/// One Python class per GP model of crates/sogp; they share the interface.
macro_rules! gp_class {
    (
        $(#[$doc:meta])*
        $py:literal, $wrapper:ident, $model:ident, $default_capacity:expr, $text_signature:literal,
        $(learning: $learn_doc:literal, $apply_doc:literal,)?
        { $($extra:tt)* }
    ) => {
        $(#[$doc])*
        #[pyclass(frozen, module = "invdyn", name = $py)]
        pub struct $wrapper {
            inner: Mutex<$model>,
        }

        impl $wrapper {
            fn attach(m: &mut $model, prior: Option<Arc<RbdPrior>>) {
                m.set_prior(prior.as_ref().map(gp_prior));
            }

            fn wrap(mut m: $model, prior: &PriorArgs<'_>) -> PyResult<Self> {
                let p = prior.make(m.n_in(), m.n_out())?;
                Self::attach(&mut m, p);
                Ok(Self { inner: Mutex::new(m) })
            }

            fn with<R: Send>(&self, py: Python<'_>, f: impl FnOnce(&mut $model) -> R + Send) -> R {
                py.detach(|| f(&mut lock(&self.inner)))
            }
        }

        #[pymethods]
        impl $wrapper {
            #[new]
            #[pyo3(signature = (n_in, n_out, capacity = None, *, prior = None,
                                prior_output = None, **params),
                   text_signature = $text_signature)]
            fn new(
                n_in: &Bound<'_, PyAny>,
                n_out: &Bound<'_, PyAny>,
                capacity: Option<&Bound<'_, PyAny>>,
                prior: Option<&Bound<'_, PyAny>>,
                prior_output: Option<&Bound<'_, PyAny>>,
                params: Option<&Bound<'_, PyDict>>,
            ) -> PyResult<Self> {
                let (n_in, n_out) = (dim("n_in", n_in)?, dim("n_out", n_out)?);
                let prior = PriorArgs::new(prior, prior_output, "prior_output")?;
                let mut map = kwargs_json(params)?;
                // `capacity=None` (or left out) is the model's default
                let capacity: Option<usize> = match capacity.filter(|c| !c.is_none()) {
                    Some(c) => Some(dim("capacity", c)?),
                    None => $default_capacity,
                };
                if let Some(c) = capacity {
                    map.insert("capacity".into(), Value::from(c));
                }
                let config = gp_config(map)?;
                let m = $model::new(config, n_in, n_out).or_raise()?;
                Self::wrap(m, &prior)
            }

            /// Learns one sample (`x` of shape `(n_in,)`, `y` of `(n_out,)`) or a batch
            /// (`(N, n_in)`, `(N, n_out)`), one update per row, in order.
            fn update(&self, py: Python<'_>, x: &Bound<'_, PyAny>, y: &Bound<'_, PyAny>) -> PyResult<()> {
                let (n_in, n_out) = self.with(py, |m| (m.n_in(), m.n_out()));
                let (x, y) = samples(x, y, n_in, n_out)?;
                learn(py, &self.inner, &x, &y, |m, x, y| m.update(x, y).map_err(|e| e.to_string()))
            }

            /// Batch training on `x` `(N, n_in)` and `y` `(N, n_out)`; hyperparameters
            /// are learned if `optimise` (the default). Returns the fit report.
            fn fit<'py>(
                &self,
                py: Python<'py>,
                x: &Bound<'py, PyAny>,
                y: &Bound<'py, PyAny>,
            ) -> PyResult<Bound<'py, PyAny>> {
                let (n_in, n_out) = self.with(py, |m| (m.n_in(), m.n_out()));
                let (x, y) = matrices(x, y, n_in, n_out)?;
                let report = self.with(py, |m| m.fit(&x, &y)).or_raise()?;
                to_py(py, &report)
            }

            /// Predictive mean and variance at one input or a batch: `(mean, var)`.
            /// The variance is the latent one; `include_noise=True` adds the noise
            /// variance (that of a new observation).
            #[pyo3(signature = (x, include_noise = None),
                   text_signature = "(self, x, include_noise=False)")]
            fn predict<'py>(
                &self,
                py: Python<'py>,
                x: &Bound<'py, PyAny>,
                include_noise: Option<&Bound<'py, PyAny>>,
            ) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyAny>)> {
                let include_noise = include_noise.map(|f| flag("include_noise", f)).transpose()?.unwrap_or(false);
                let (n_in, n_out) = self.with(py, |m| (m.n_in(), m.n_out()));
                let x = rows("x", x, n_in)?;
                let [mean, var] = per_sample(py, &self.inner, &x, [n_out, n_out], |m, x, [y, v]| {
                    m.predict(x, y, v).map_err(|e| e.to_string())?;
                    if include_noise {
                        for (j, v) in v.iter_mut().enumerate() {
                            *v += m.noise_variance(j);
                        }
                    }
                    Ok(())
                })?;
                Ok((mean, var))
            }

            /// Noise variance of each output (raw output units).
            #[getter]
            fn noise_variance<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
                let v = self.with(py, |m| (0..m.n_out()).map(|j| m.noise_variance(j)).collect::<Vec<_>>());
                let n = v.len();
                out(py, None, &[n], v)
            }

            /// Attaches a Robot as prior mean (or removes it with `None`).
            #[pyo3(signature = (prior, output = None),
                   text_signature = "(self, prior, output='torque')")]
            fn set_prior(&self, py: Python<'_>, prior: Option<&Bound<'_, PyAny>>, output: Option<&Bound<'_, PyAny>>) -> PyResult<()> {
                let prior = PriorArgs::new(prior, output, "output")?;
                let (n_in, n_out) = self.with(py, |m| (m.n_in(), m.n_out()));
                let p = prior.make(n_in, n_out)?;
                self.with(py, |m| Self::attach(m, p));
                Ok(())
            }

            /// Number of inputs.
            #[getter]
            fn n_in(&self, py: Python<'_>) -> usize {
                self.with(py, |m| m.n_in())
            }

            /// Number of outputs.
            #[getter]
            fn n_out(&self, py: Python<'_>) -> usize {
                self.with(py, |m| m.n_out())
            }

            /// The configuration as a dict.
            #[getter]
            fn config<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
                let c = self.with(py, |m| m.config().clone());
                to_py(py, &c)
            }

            /// Statistics as a dict.
            fn stats<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
                let s = self.with(py, |m| m.stats());
                to_py(py, &s)
            }

            /// Saves the model as JSON (the prior is not saved).
            fn save(&self, py: Python<'_>, path: &Bound<'_, PyAny>) -> PyResult<()> {
                let path = crate::convert::path("path", path, "a path (str or os.PathLike)")?;
                self.with(py, |m| m.save(&path)).or_raise()
            }

            /// The model as a JSON string.
            fn to_json(&self, py: Python<'_>) -> PyResult<String> {
                self.with(py, |m| m.to_json()).or_raise()
            }

            /// Loads a model saved by `save`; attach the prior again with `prior=`.
            #[staticmethod]
            #[pyo3(signature = (path, *, prior = None, prior_output = None),
                   text_signature = "(path, *, prior=None, prior_output='torque')")]
            fn load(py: Python<'_>, path: &Bound<'_, PyAny>, prior: Option<&Bound<'_, PyAny>>, prior_output: Option<&Bound<'_, PyAny>>) -> PyResult<Self> {
                let prior = PriorArgs::new(prior, prior_output, "prior_output")?;
                let m = $model::from_json(&model_text(py, concat!($py, " model"), path)?).or_raise()?;
                Self::wrap(m, &prior)
            }

            /// A model from `to_json` text.
            #[staticmethod]
            #[pyo3(signature = (text, *, prior = None, prior_output = None),
                   text_signature = "(text, *, prior=None, prior_output='torque')")]
            fn from_json(text: &Bound<'_, PyAny>, prior: Option<&Bound<'_, PyAny>>, prior_output: Option<&Bound<'_, PyAny>>) -> PyResult<Self> {
                let text = string("text", text, "a model's JSON text (str)")?;
                let prior = PriorArgs::new(prior, prior_output, "prior_output")?;
                let m = $model::from_json(&text).or_raise()?;
                Self::wrap(m, &prior)
            }

            $(
                #[doc = $learn_doc]
                fn learn_step(&self, py: Python<'_>) -> Option<LearnStep> {
                    self.with(py, |m| m.learn_step().map(|(j, s)| LearnStep::new(j, s, m.step_progress(j))))
                }

                #[doc = $apply_doc]
                fn apply_learned_now(&self, py: Python<'_>) {
                    self.with(py, |m| m.apply_learned_now())
                }
            )?

            $($extra)*
        }
    };
}

/// What one `learn_step()` of a `Sogp` / `Spgp` did (`invdyn.LearnStep`).
#[pyclass(frozen, module = "invdyn", name = "LearnStep", eq, get_all)]
#[derive(Clone, PartialEq)]
pub struct LearnStep {
    /// The output whose optimisation advanced (round robin).
    output: usize,
    /// `"not_enough_data"` (fewer than 8 distinct samples), `"running"` (an
    /// optimisation or its validation is under way), `"swapped"` (one finished and its
    /// hyperparameters were swapped in) or `"kept"` (one finished without improving:
    /// the hyperparameters stay).
    state: &'static str,
    /// Optimiser iterations of this output's current optimisation (`None` where the
    /// model does not report them).
    iteration: Option<usize>,
    /// Objective evaluations of it.
    evaluations: Option<usize>,
    /// The best objective (negative log evidence, normalised units) it reached so far,
    /// `None` before its first evaluation.
    objective: Option<f64>,
}

impl LearnStep {
    fn new(output: usize, s: LearnStatus, progress: Option<(usize, usize, f64)>) -> Self {
        let state = match s {
            LearnStatus::NotEnoughData => "not_enough_data",
            LearnStatus::Running => "running",
            LearnStatus::Swapped => "swapped",
            LearnStatus::Kept => "kept",
        };
        let (iteration, evaluations, objective) = match progress {
            Some((i, e, f)) => (Some(i), Some(e), f.is_finite().then_some(f)),
            None => (None, None, None),
        };
        Self {
            output,
            state,
            iteration,
            evaluations,
            objective,
        }
    }
}

#[pymethods]
impl LearnStep {
    fn __repr__(&self) -> String {
        let opt = |v: Option<String>| v.unwrap_or_else(|| "None".into());
        format!(
            "LearnStep(output={}, state={:?}, iteration={}, evaluations={}, objective={})",
            self.output,
            self.state,
            opt(self.iteration.map(|i| i.to_string())),
            opt(self.evaluations.map(|i| i.to_string())),
            opt(self.objective.map(|f| f.to_string()))
        )
    }
}

/// The progress of output `j`'s hyperparameter optimisation: `(iterations,
/// evaluations, best objective)`, where the model exposes it.
trait StepProgress {
    fn step_progress(&self, j: usize) -> Option<(usize, usize, f64)>;
}

impl StepProgress for Sogp {
    fn step_progress(&self, j: usize) -> Option<(usize, usize, f64)> {
        self.learner(j).map(|l| {
            let n = l.ncg();
            (n.iterations(), n.evaluations(), n.best_value())
        })
    }
}

impl StepProgress for Spgp {
    fn step_progress(&self, _j: usize) -> Option<(usize, usize, f64)> {
        None
    }
}

gp_class!(
    /// Sparse online Gaussian process (Csato and Opper; thesis Algorithm 3) with at most
    /// `capacity` basis vectors per output. Parameters are `GpConfig`'s keys
    /// (`kernel`, `lengthscales`, `signal_variance`, `noise_variance`, `noise_floor`,
    /// `optimise`, `max_iterations`, `tolerance`, `window`, `norm_in`, `norm_out`,
    /// `novelty`, `eta_scaling`, `rebuild_every`, `jitter`, `learn_every`,
    /// `learn_objective`, `seed`, ...).
    "Sogp", PySogp, Sogp, Some(35),
    "(n_in, n_out, capacity=35, *, prior=None, prior_output='torque', **params)",
    learning:
        " One bounded step of online hyperparameter learning (one output, round\n \
         robin): `None` if `optimise` is off, else a `LearnStep`.",
        " Ends running optimisations and swaps in the best hyperparameters so far.",
    {
        /// Basis vectors in use, per output.
        #[getter]
        fn basis_vectors(&self, py: Python<'_>) -> Vec<usize> {
            self.with(py, |m| m.stats().outputs.iter().map(|o| o.basis_vectors).collect())
        }

        fn __repr__(&self, py: Python<'_>) -> String {
            self.with(py, |m| {
                let bv: Vec<usize> = m.stats().outputs.iter().map(|o| o.basis_vectors).collect();
                format!("Sogp(n_in={}, n_out={}, basis_vectors={bv:?})", m.n_in(), m.n_out())
            })
        }
    }
);

gp_class!(
    /// SPGP / FITC sparse GP (Snelson and Ghahramani; thesis 3.2.4) with `capacity`
    /// pseudo-inputs per output; train with `fit`, then `update` incrementally.
    /// Parameters as for `Sogp`.
    "Spgp", PySpgp, Spgp, Some(35),
    "(n_in, n_out, capacity=35, *, prior=None, prior_output='torque', **params)",
    learning:
        " One bounded step of incremental re-optimisation: `None` if `optimise` is\n \
         off, else a `LearnStep`.",
        " Ends running re-optimisations and swaps in the best result so far.",
    {
        /// Pseudo-inputs per output.
        #[getter]
        fn pseudo_inputs(&self, py: Python<'_>) -> Vec<usize> {
            self.with(py, |m| m.stats().outputs.iter().map(|o| o.pseudo_inputs).collect())
        }

        fn __repr__(&self, py: Python<'_>) -> String {
            self.with(py, |m| {
                let p: Vec<usize> = m.stats().outputs.iter().map(|o| o.pseudo_inputs).collect();
                format!("Spgp(n_in={}, n_out={}, pseudo_inputs={p:?})", m.n_in(), m.n_out())
            })
        }
    }
);

gp_class!(
    /// Exact GP regression (thesis 3.2.3), the reference for the sparse models: `fit`
    /// on a batch, or `update` point by point up to `capacity` points (default 1000,
    /// or the size of the `fit` batch). Parameters as for `Sogp`.
    "Gpr", PyGpr, Gpr, Option::<usize>::None,
    "(n_in, n_out, capacity=None, *, prior=None, prior_output='torque', **params)",
    {
        /// Training points held.
        #[getter]
        fn points(&self, py: Python<'_>) -> usize {
            self.with(py, |m| m.stats().points)
        }

        fn __repr__(&self, py: Python<'_>) -> String {
            self.with(py, |m| {
                format!("Gpr(n_in={}, n_out={}, points={})", m.n_in(), m.n_out(), m.stats().points)
            })
        }
    }
);
