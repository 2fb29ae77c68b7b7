//! Conversions between Python objects and the core's slices, matrices and JSON values.

use std::path::PathBuf;

use numpy::ndarray::{ArrayD, IxDyn};
use numpy::{IntoPyArray, PyArrayDyn, PyArrayMethods};
use pyo3::IntoPyObjectExt;
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyBytes, PyDict, PyFloat, PyInt, PyList, PyString, PyTuple};
use serde_json::{Map, Value};

use crate::error::{raise, type_error};

/// `(6,)`, `(N, 6)`, ... as numpy prints shapes.
pub(crate) fn shape_str(shape: &[usize]) -> String {
    match shape {
        [n] => format!("({n},)"),
        _ => format!(
            "({})",
            shape
                .iter()
                .map(|d| d.to_string())
                .collect::<Vec<_>>()
                .join(", ")
        ),
    }
}

/// A float64 array copied out of a Python argument (anything `numpy.asarray` takes).
pub(crate) struct Arg {
    /// The argument's name, for messages.
    pub name: &'static str,
    /// Its shape.
    pub shape: Vec<usize>,
    /// Its values in row-major (C) order.
    pub data: Vec<f64>,
}

/// The name of `obj`'s type as Python prints it (`str`, `list`, `ndarray`), for messages.
pub(crate) fn type_name(obj: &Bound<'_, PyAny>) -> String {
    obj.get_type()
        .name()
        .map(|n| n.to_string())
        .unwrap_or_else(|_| "?".into())
}

/// What a message says was given in place of numbers: `str`, `list holding str`,
/// `ndarray of str`.
fn given(obj: &Bound<'_, PyAny>, plain: Option<&Bound<'_, PyAny>>) -> String {
    let outer = type_name(obj);
    let Some(plain) = plain else {
        return outer;
    };
    let inner = plain
        .getattr("flat")
        .and_then(|flat| {
            for item in flat.try_iter()? {
                let item = item?;
                if item.is_instance_of::<PyString>() || item.extract::<f64>().is_err() {
                    return Ok(Some(type_name(&item)));
                }
            }
            Ok(None)
        })
        .ok()
        .flatten();
    match inner {
        Some(inner) => format!("{outer} holding {inner}"),
        None => outer,
    }
}

/// Reads `obj` as a float64 array (`expected` says, after "must be", what the argument
/// `name` may be). Numbers of any numpy dtype and (nested) sequences of them are taken;
/// anything else (a `str`, `None`, a `dict`, strings or objects inside a list, complex
/// numbers) raises `InvdynTypeError`, rows of different lengths `InvdynValueError`. The
/// values are copied, so that batch loops can run without the GIL while Python code
/// might touch the original.
pub(crate) fn array(name: &'static str, obj: &Bound<'_, PyAny>, expected: &str) -> PyResult<Arg> {
    let copy = |a: &Bound<'_, PyArrayDyn<f64>>| {
        let ro = a.readonly();
        let view = ro.as_array();
        Arg {
            name,
            shape: view.shape().to_vec(),
            data: view.iter().copied().collect(),
        }
    };
    // the fast path of the control loop: a float64 array
    if let Ok(a) = obj.cast::<PyArrayDyn<f64>>() {
        return Ok(copy(a));
    }
    let refuse = |got: String| type_error(format!("`{name}` must be {expected}, got {got}"));
    if obj.is_none()
        || obj.is_instance_of::<PyString>()
        || obj.is_instance_of::<PyBytes>()
        || obj.is_instance_of::<PyDict>()
        || obj.is_instance_of::<PyBool>()
    {
        return Err(refuse(type_name(obj)));
    }
    let np = obj.py().import("numpy")?;
    let plain = match np.call_method1("asarray", (obj,)) {
        Ok(p) => p,
        Err(e) if e.is_instance_of::<PyValueError>(obj.py()) => {
            return Err(raise(format!(
                "`{name}` must be {expected}, but its rows have different lengths"
            )));
        }
        Err(_) => return Err(refuse(type_name(obj))),
    };
    let kind: String = plain.getattr("dtype")?.getattr("kind")?.extract()?;
    match kind.as_str() {
        "b" | "i" | "u" | "f" | "O" => {}
        "c" => return Err(refuse(format!("{} of complex numbers", type_name(obj)))),
        _ => return Err(refuse(given(obj, Some(&plain)))),
    }
    let floats = plain
        .call_method1("astype", ("float64",))
        .map_err(|_| refuse(given(obj, Some(&plain))))?;
    let a = floats
        .cast::<PyArrayDyn<f64>>()
        .map_err(|_| refuse(type_name(obj)))?;
    Ok(copy(a))
}

/// A number argument (a Python or numpy int or float; a `bool` or `str` is refused with
/// `InvdynTypeError`); `expected` says what it may be, after "must be".
pub(crate) fn number(name: &str, obj: &Bound<'_, PyAny>, expected: &str) -> PyResult<f64> {
    if obj.is_instance_of::<PyBool>() || obj.is_instance_of::<PyString>() {
        return Err(type_error(format!(
            "`{name}` must be {expected}, got {}",
            type_name(obj)
        )));
    }
    obj.extract::<f64>().map_err(|_| {
        type_error(format!(
            "`{name}` must be {expected}, got {}",
            type_name(obj)
        ))
    })
}

/// An integer argument (a Python or numpy int; a `bool`, a float or a `str` is refused
/// with `InvdynTypeError`).
pub(crate) fn integer(name: &str, obj: &Bound<'_, PyAny>, expected: &str) -> PyResult<i64> {
    let refuse = || {
        type_error(format!(
            "`{name}` must be {expected}, got {}",
            type_name(obj)
        ))
    };
    if obj.is_instance_of::<PyBool>() || obj.is_instance_of::<PyString>() {
        return Err(refuse());
    }
    match obj.extract::<i64>() {
        Ok(v) => Ok(v),
        Err(e) if e.is_instance_of::<pyo3::exceptions::PyOverflowError>(obj.py()) => Err(raise(
            format!("`{name}` must be {expected}, got {obj} (too large)"),
        )),
        Err(_) => Err(refuse()),
    }
}

/// A dimension (`n_in`, `capacity`, ...): a non-negative integer.
pub(crate) fn dim(name: &str, obj: &Bound<'_, PyAny>) -> PyResult<usize> {
    let v = integer(name, obj, "a non-negative integer")?;
    usize::try_from(v).map_err(|_| raise(format!("`{name}` must be non-negative, got {v}")))
}

/// A `str` argument (`InvdynTypeError` for anything else).
pub(crate) fn string(name: &str, obj: &Bound<'_, PyAny>, expected: &str) -> PyResult<String> {
    obj.cast::<PyString>().map(|s| s.to_string()).map_err(|_| {
        type_error(format!(
            "`{name}` must be {expected}, got {}",
            type_name(obj)
        ))
    })
}

/// An optional `str` argument (`None` gives `None`).
pub(crate) fn opt_string(
    name: &str,
    obj: Option<&Bound<'_, PyAny>>,
    expected: &str,
) -> PyResult<Option<String>> {
    obj.filter(|o| !o.is_none())
        .map(|o| string(name, o, expected))
        .transpose()
}

/// A `bool` argument (`True` / `False` or a numpy bool; `InvdynTypeError` for anything
/// else, an int included).
pub(crate) fn flag(name: &str, obj: &Bound<'_, PyAny>) -> PyResult<bool> {
    obj.extract::<bool>().map_err(|_| {
        type_error(format!(
            "`{name}` must be True or False, got {}",
            type_name(obj)
        ))
    })
}

/// A path argument: a `str` or an `os.PathLike` (`InvdynTypeError` for anything else).
pub(crate) fn path(name: &str, obj: &Bound<'_, PyAny>, expected: &str) -> PyResult<PathBuf> {
    let refuse = || {
        type_error(format!(
            "`{name}` must be {expected}, got {}",
            type_name(obj)
        ))
    };
    if obj.is_instance_of::<PyBytes>() {
        return Err(refuse());
    }
    obj.extract::<PathBuf>().map_err(|_| refuse())
}

/// Samples of a fixed width: one `(width,)` or a batch `(N, width)`.
pub(crate) struct Rows {
    /// The argument's name, for messages.
    pub name: &'static str,
    /// `Some(N)` for a batch, `None` for a single sample.
    pub batch: Option<usize>,
    /// Values per sample.
    pub width: usize,
    /// Row-major values.
    pub data: Vec<f64>,
}

impl Rows {
    /// Number of samples (1 for a single one).
    pub fn len(&self) -> usize {
        self.batch.unwrap_or(1)
    }

    /// Sample `i`.
    pub fn row(&self, i: usize) -> &[f64] {
        &self.data[i * self.width..(i + 1) * self.width]
    }

    /// Refuses NaN and infinite values, naming the first (`x[3, 1]`), before a batch is
    /// learned, so that a bad row does not leave a batch half learned.
    pub fn check_finite(&self) -> PyResult<()> {
        if let Some(k) = self.data.iter().position(|v| !v.is_finite()) {
            let (i, j) = (k / self.width.max(1), k % self.width.max(1));
            let at = match self.batch {
                Some(_) => format!("{i}, {j}"),
                None => j.to_string(),
            };
            return Err(raise(format!(
                "`{}[{at}]` is not finite ({})",
                self.name, self.data[k]
            )));
        }
        Ok(())
    }
}

/// Reads `obj` as one sample of `width` values or a batch of them.
pub(crate) fn rows(name: &'static str, obj: &Bound<'_, PyAny>, width: usize) -> PyResult<Rows> {
    let expected = format!(
        "one sample (a sequence or 1-D array of {width} numbers) or a batch of shape (N, {width})"
    );
    let a = array(name, obj, &expected)?;
    if a.shape.is_empty() {
        return Err(type_error(format!(
            "`{name}` must be {expected}, got {} (a single number)",
            type_name(obj)
        )));
    }
    let batch = match a.shape.as_slice() {
        [w] if *w == width => None,
        [n, w] if *w == width => Some(*n),
        s => {
            return Err(raise(format!(
                "`{name}` must have shape ({width},) or (N, {width}), got {}",
                shape_str(s)
            )));
        }
    };
    Ok(Rows {
        name: a.name,
        batch,
        width,
        data: a.data,
    })
}

/// Reads `obj` as a batch `(N, width)` (rows are samples).
pub(crate) fn batch(name: &'static str, obj: &Bound<'_, PyAny>, width: usize) -> PyResult<Rows> {
    let r = rows(name, obj, width)?;
    if r.batch.is_none() {
        return Err(raise(format!(
            "`{name}` must be a batch of shape (N, {width}) (rows are samples), got ({width},)"
        )));
    }
    Ok(r)
}

/// Checks that every argument is a single sample, or that all are batches of the same
/// length; returns that layout.
pub(crate) fn same_layout(args: &[&Rows]) -> PyResult<Option<usize>> {
    let first = args[0];
    for a in &args[1..] {
        if a.batch != first.batch {
            let describe = |r: &Rows| match r.batch {
                Some(n) => format!("a batch of {n} rows"),
                None => "a single sample".to_string(),
            };
            return Err(raise(format!(
                "`{}` is {} but `{}` is {}",
                first.name,
                describe(first),
                a.name,
                describe(a)
            )));
        }
    }
    Ok(first.batch)
}

/// Prefixes an error of row `i` of a batch with the row.
pub(crate) fn at_row(batch: Option<usize>, i: usize, e: impl std::fmt::Display) -> String {
    match batch {
        Some(_) => format!("row {i}: {e}"),
        None => e.to_string(),
    }
}

/// A numpy array of `shape` (prefixed by the batch length for a batch) from row-major data.
pub(crate) fn out<'py>(
    py: Python<'py>,
    batch: Option<usize>,
    shape: &[usize],
    data: Vec<f64>,
) -> PyResult<Bound<'py, PyAny>> {
    let mut full: Vec<usize> = batch.into_iter().collect();
    full.extend_from_slice(shape);
    let a = ArrayD::from_shape_vec(IxDyn(&full), data).map_err(|e| raise(e.to_string()))?;
    Ok(a.into_pyarray(py).into_any())
}

/// A 1-D numpy array.
pub(crate) fn vec1<'py>(py: Python<'py>, v: Vec<f64>) -> PyResult<Bound<'py, PyAny>> {
    let n = v.len();
    out(py, None, &[n], v)
}

/// Keyword arguments as a JSON object (the config structs of the core deserialize
/// from it with their file keys).
pub(crate) fn kwargs_json(kwargs: Option<&Bound<'_, PyDict>>) -> PyResult<Map<String, Value>> {
    let mut map = Map::new();
    if let Some(kw) = kwargs {
        for (k, v) in kw.iter() {
            let key: String = k.extract()?;
            let value = to_json(&v).map_err(|e| match e {
                JsonError::Type(e) => type_error(format!("parameter `{key}`: {e}")),
                JsonError::Value(e) => raise(format!("parameter `{key}`: {e}")),
            })?;
            map.insert(key, value);
        }
    }
    Ok(map)
}

/// Why a Python value has no JSON form: its type (or a key's) or its value.
pub(crate) enum JsonError {
    /// A type JSON has no form for (a dict key that is not a `str`, a `Robot`, ...).
    Type(String),
    /// A value out of range (an infinite float, a huge integer).
    Value(String),
}

/// A Python value (None, bool, int, float, str, list, tuple, dict, numpy array or
/// scalar) as JSON.
pub(crate) fn to_json(obj: &Bound<'_, PyAny>) -> Result<Value, JsonError> {
    let ty = |e: String| JsonError::Type(e);
    if obj.is_none() {
        return Ok(Value::Null);
    }
    if obj.is_instance_of::<PyBool>() {
        return obj
            .extract::<bool>()
            .map(Value::Bool)
            .map_err(|e| ty(e.to_string()));
    }
    if obj.is_instance_of::<PyInt>() {
        if let Ok(i) = obj.extract::<i64>() {
            return Ok(Value::from(i));
        }
        return obj
            .extract::<u64>()
            .map(Value::from)
            .map_err(|_| JsonError::Value(format!("the integer {obj} is out of range")));
    }
    if obj.is_instance_of::<PyFloat>() {
        let f: f64 = obj.extract().map_err(|e: PyErr| ty(e.to_string()))?;
        return serde_json::Number::from_f64(f)
            .map(Value::Number)
            .ok_or_else(|| JsonError::Value(format!("{f} is not finite")));
    }
    if let Ok(s) = obj.cast::<PyString>() {
        return Ok(Value::String(s.to_string()));
    }
    if let Ok(l) = obj.cast::<PyList>() {
        return l
            .iter()
            .map(|v| to_json(&v))
            .collect::<Result<_, _>>()
            .map(Value::Array);
    }
    if let Ok(t) = obj.cast::<PyTuple>() {
        return t
            .iter()
            .map(|v| to_json(&v))
            .collect::<Result<_, _>>()
            .map(Value::Array);
    }
    if let Ok(d) = obj.cast::<PyDict>() {
        let mut map = Map::new();
        for (k, v) in d.iter() {
            let key: String = k.extract().map_err(|_| {
                ty(format!(
                    "dictionary keys must be str, got {}",
                    type_name(&k)
                ))
            })?;
            map.insert(key, to_json(&v)?);
        }
        return Ok(Value::Object(map));
    }
    // numpy arrays and scalars
    if obj.hasattr("tolist").unwrap_or(false) {
        let plain = obj
            .call_method0("tolist")
            .map_err(|e| ty(format!("cannot convert a {}: {e}", type_name(obj))))?;
        if !plain.is(obj) {
            return to_json(&plain);
        }
    }
    Err(ty(format!(
        "got {}; a parameter is a number, bool, str, None, or a list or dict of them",
        type_name(obj)
    )))
}

/// A JSON value as plain Python objects (dict, list, float, int, str, bool, None).
pub(crate) fn from_json<'py>(py: Python<'py>, v: &Value) -> PyResult<Bound<'py, PyAny>> {
    Ok(match v {
        Value::Null => py.None().into_bound(py),
        Value::Bool(b) => b.into_bound_py_any(py)?,
        Value::Number(n) => {
            if let Some(i) = n.as_i64() {
                i.into_bound_py_any(py)?
            } else if let Some(u) = n.as_u64() {
                u.into_bound_py_any(py)?
            } else {
                n.as_f64().unwrap_or(f64::NAN).into_bound_py_any(py)?
            }
        }
        Value::String(s) => s.into_bound_py_any(py)?,
        Value::Array(a) => {
            let l = PyList::empty(py);
            for x in a {
                l.append(from_json(py, x)?)?;
            }
            l.into_any()
        }
        Value::Object(o) => {
            let d = PyDict::new(py);
            for (k, x) in o {
                d.set_item(k, from_json(py, x)?)?;
            }
            d.into_any()
        }
    })
}

/// Any serialisable core value (statistics, reports, configurations) as Python objects.
pub(crate) fn to_py<'py, T: serde::Serialize>(
    py: Python<'py>,
    v: &T,
) -> PyResult<Bound<'py, PyAny>> {
    let value = serde_json::to_value(v).map_err(|e| raise(e.to_string()))?;
    from_json(py, &value)
}
