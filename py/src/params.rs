//! The learners' parameters in the user's terms: one table per configuration struct
//! (`invdyn_lwpr::LwprConfig`, `invdyn_sogp::GpConfig`) with every key, what it accepts
//! and what it means. The table is the one source of the Python docstrings (through
//! `_invdyn._config_keys`) and of the messages of a parameter that does not parse; the
//! defaults come from the structs' own `Default`, serialised, so they cannot drift. A
//! pytest test checks the tables against the keys the structs accept.

use invdyn_lwpr::LwprConfig;
use invdyn_sogp::GpConfig;
use pyo3::prelude::*;
use serde::Serialize;
use serde::de::DeserializeOwned;
use serde_json::{Map, Value};

use crate::convert::from_json;
use crate::error::{raise, type_error};

/// One configuration key.
pub(crate) struct Key {
    /// The key (the config-file and keyword name).
    pub name: &'static str,
    /// What values it accepts, as a phrase after "must be".
    pub accepts: &'static str,
    /// The default in words where the struct's default is "unset" (`None`), else "".
    pub unset: &'static str,
    /// What it does.
    pub meaning: &'static str,
}

const fn key(
    name: &'static str,
    accepts: &'static str,
    unset: &'static str,
    meaning: &'static str,
) -> Key {
    Key {
        name,
        accepts,
        unset,
        meaning,
    }
}

/// Every key of `LwprConfig`.
pub(crate) const LWPR_KEYS: &[Key] = &[
    key(
        "init_D",
        "a positive number (times the identity), a list of n_in numbers (the diagonal) or an n_in x n_in matrix (a list of rows)",
        "",
        "initial distance metric D of new receptive fields (3.6), normalised input units",
    ),
    key(
        "init_alpha",
        "a positive number, a list of n_in numbers or an n_in x n_in matrix (a list of rows)",
        "",
        "initial learning rates of the metric's elements (3.8)",
    ),
    key(
        "w_gen",
        "a number in (0, 1)",
        "",
        "a receptive field is created where no field is activated above this",
    ),
    key(
        "w_prune",
        "a positive number",
        "",
        "of two fields both activated above this the narrower is pruned (1 disables pruning)",
    ),
    key(
        "penalty",
        "a non-negative number",
        "",
        "penalty gamma of the cost (3.9), used as gamma / n_in",
    ),
    key(
        "diag_only",
        "a bool",
        "",
        "learn only the diagonal of the distance metric",
    ),
    key(
        "meta",
        "a bool",
        "",
        "meta-learn the learning rates (incremental delta-bar-delta)",
    ),
    key("meta_rate", "a positive number", "", "meta learning rate"),
    key(
        "update_D",
        "a bool",
        "",
        "learn the distance metric at all (3.8)",
    ),
    key(
        "init_lambda",
        "a number in (0, 1]",
        "",
        "initial forgetting factor",
    ),
    key(
        "final_lambda",
        "a number in (0, 1]",
        "",
        "final forgetting factor",
    ),
    key(
        "tau_lambda",
        "a number in [0, 1]",
        "",
        "annealing rate of the forgetting factor",
    ),
    key(
        "init_S2",
        "a positive number",
        "",
        "initial projection variances",
    ),
    key(
        "add_threshold",
        "a positive number",
        "",
        "a projection is added when the last one cut the CV error below this fraction",
    ),
    key(
        "kernel",
        "\"gaussian\" or \"bisquare\"",
        "",
        "receptive-field kernel of q = (x-c)^T D (x-c)",
    ),
    key(
        "norm_in",
        "a positive number, a list of n_in numbers or \"std\"",
        "",
        "inputs are divided by these (\"std\": the columns' standard deviations of the first batch)",
    ),
    key(
        "norm_out",
        "a positive number, a list of n_out numbers or \"std\"",
        "",
        "outputs are divided by these (\"std\" as for norm_in)",
    ),
    key(
        "cutoff",
        "a number in [0, 1]",
        "",
        "fields activated at or below this are ignored in predictions",
    ),
    key(
        "max_rfs",
        "an integer in 1..=100000",
        "",
        "capacity: receptive fields per output, preallocated (stats() says whether it was reached)",
    ),
    key(
        "max_projections",
        "a positive integer or None",
        "min(n_in, 10)",
        "capacity: PLS projections per receptive field",
    ),
    key(
        "pool_full",
        "\"skip\" or \"replace_weakest\"",
        "",
        "what happens when a new field is due but the pool is full",
    ),
    key(
        "prior_weight",
        "a positive number or None",
        "2 n_in + 1",
        "pseudo-count of a field initialised from the prior (thesis 5.2)",
    ),
    key(
        "prior_tol",
        "a positive number",
        "",
        "perturbation step for the prior's slope where it has no analytic one",
    ),
    key(
        "outlier_gate",
        "a positive number or None",
        "off",
        "refuse (and count) a sample whose residual exceeds this many confidences",
    ),
];

/// Every key of `GpConfig`.
pub(crate) const GP_KEYS: &[Key] = &[
    key(
        "capacity",
        "a positive integer or None",
        "35 for Sogp and Spgp; for Gpr 1000 or the size of the fit batch",
        "basis vectors (Sogp), pseudo-inputs (Spgp) or points (Gpr) per output",
    ),
    key(
        "kernel",
        "\"se-ard\" or \"se\"",
        "",
        "squared-exponential kernel with one lengthscale per input, or one for all (3.11)",
    ),
    key(
        "lengthscales",
        "a list of 1 or n_in positive numbers, or None",
        "from the training data",
        "initial lengthscales, normalised input units",
    ),
    key(
        "signal_variance",
        "a positive number or None",
        "from the training data",
        "initial signal variance sf^2, normalised output units",
    ),
    key(
        "noise_variance",
        "a positive number or None",
        "from the training data",
        "initial noise variance sn^2, normalised output units",
    ),
    key(
        "noise_floor",
        "a non-negative number",
        "",
        "lower bound of the noise variance",
    ),
    key("optimise", "a bool", "", "learn the hyperparameters"),
    key(
        "max_iterations",
        "a non-negative integer",
        "",
        "optimiser iterations of online learning and of Gpr.fit",
    ),
    key(
        "fit_max_iterations",
        "a non-negative integer",
        "",
        "optimiser iterations of Spgp.fit",
    ),
    key(
        "tolerance",
        "a non-negative number",
        "",
        "optimiser stop: gradient norm relative to the initial one",
    ),
    key(
        "line_search_iterations",
        "a non-negative integer",
        "",
        "secant steps per line search",
    ),
    key(
        "window",
        "a non-negative integer or None",
        "100 for Sogp, 2000 for Spgp, 1000 for Gpr",
        "recent samples online optimisation uses",
    ),
    key(
        "norm_in",
        "a list of 1 or n_in positive numbers, or None",
        "1",
        "inputs are divided by these",
    ),
    key(
        "norm_out",
        "a list of 1 or n_out positive numbers, or None",
        "1",
        "outputs are divided by these",
    ),
    key(
        "novelty",
        "a non-negative number",
        "",
        "Sogp novelty threshold relative to k(x, x)",
    ),
    key(
        "eta_scaling",
        "a bool",
        "",
        "scale Sogp's projected update by 1 / (1 + gamma r)",
    ),
    key(
        "rebuild_every",
        "a non-negative integer",
        "",
        "rebuild Sogp's inverse kernel matrix every this many updates (0 never)",
    ),
    key(
        "jitter",
        "a non-negative number or None",
        "1e-8 for Sogp, 1e-6 for Spgp",
        "jitter times sf^2 added to factorised kernel matrices",
    ),
    key(
        "learn_every",
        "a positive integer",
        "",
        "during Sogp.fit, one hyperparameter step every this many samples",
    ),
    key(
        "learn_objective",
        "\"vfe\", \"fitc\", \"dtc\" or \"exact\"",
        "",
        "what Sogp's online hyperparameter learning minimises",
    ),
    key(
        "validate_swap",
        "a bool",
        "",
        "swap learned hyperparameters in only if better on the current data",
    ),
    key(
        "restart_growth",
        "0 or a number greater than 1",
        "",
        "restart a running optimisation when the data grew by this factor (0 never)",
    ),
    key(
        "seed",
        "a non-negative integer",
        "",
        "seed of everything random",
    ),
    key(
        "learn_step_flops",
        "a non-negative integer",
        "",
        "work of one learn_step in floating-point operations (0: one whole evaluation)",
    ),
    key(
        "outlier_gate",
        "a positive number or None",
        "off",
        "refuse a sample whose standardised residual exceeds this",
    ),
    key(
        "hyper_trust",
        "a positive number up to 30 or None",
        "off",
        "trust region of online learning: log-hyperparameters stay this close to their start",
    ),
];

/// The options of `Robot.ik` (`invdyn_dynamics::ik::IkOptions`).
pub(crate) const IK_KEYS: &[Key] = &[
    key(
        "max_iterations",
        "a positive integer",
        "",
        "damped least-squares steps at most",
    ),
    key(
        "position_tolerance",
        "a positive number (m)",
        "",
        "convergence threshold on the position error",
    ),
    key(
        "orientation_tolerance",
        "a positive number (rad)",
        "",
        "convergence threshold on the rotation angle",
    ),
    key(
        "damping",
        "a positive number",
        "",
        "initial damping of the damped least squares (2.9)",
    ),
    key(
        "max_step",
        "a positive number (rad or m)",
        "",
        "largest joint change per step",
    ),
    key(
        "respect_limits",
        "a bool",
        "",
        "keep every iterate within the joint limits",
    ),
];

/// Whether `v` is of a kind (number, bool, str, list, None) that `accepts` (a key's
/// "must be" phrase) allows: a value of another kind is a wrong type, one of an allowed
/// kind that does not parse a wrong value.
fn kind_allowed(accepts: &str, v: &Value) -> bool {
    match v {
        Value::Null => accepts.contains("None"),
        Value::Bool(_) => accepts.contains("bool"),
        Value::Number(n) => {
            accepts.contains("number")
                || accepts.starts_with("0 or")
                || (accepts.contains("integer") && (n.is_i64() || n.is_u64()))
        }
        Value::String(_) => accepts.contains('"'),
        Value::Array(_) => accepts.contains("list") || accepts.contains("matrix"),
        Value::Object(_) => false,
    }
}

/// The Python type name of a JSON value (what the user passed), for messages.
fn python_type(v: &Value) -> &'static str {
    match v {
        Value::Null => "None",
        Value::Bool(_) => "bool",
        Value::Number(n) if n.is_f64() => "float",
        Value::Number(_) => "int",
        Value::String(_) => "str",
        Value::Array(_) => "list",
        Value::Object(_) => "dict",
    }
}

/// A value as the user wrote it, for messages (JSON is close to Python's literals).
fn shown(v: &Value) -> String {
    let s = v.to_string();
    if s.chars().count() > 60 {
        format!("{}...", s.chars().take(57).collect::<String>())
    } else {
        s
    }
}

/// Parses `params` into the configuration `T` of `what` ("LWPR", "GP", "IK"); an error
/// names the key and what it accepts (never the struct's or serde's type names): an
/// `InvdynTypeError` for a value of a kind the key does not take (a `str` for a number),
/// an `InvdynValueError` for an unknown key or a value out of range.
pub(crate) fn parse<T: DeserializeOwned>(
    what: &str,
    keys: &[Key],
    params: Map<String, Value>,
) -> PyResult<T> {
    if let Ok(c) = serde_json::from_value(Value::Object(params.clone())) {
        return Ok(c);
    }
    for (k, v) in &params {
        let Some(entry) = keys.iter().find(|e| e.name == k) else {
            let near = keys
                .iter()
                .find(|e| e.name.eq_ignore_ascii_case(k))
                .map(|e| format!(" (did you mean `{}`?)", e.name))
                .unwrap_or_default();
            let all: Vec<&str> = keys.iter().map(|e| e.name).collect();
            return Err(raise(format!(
                "unknown {what} parameter `{k}`{near}; the parameters are {}",
                all.join(", ")
            )));
        };
        let mut one = Map::new();
        one.insert(k.clone(), v.clone());
        if serde_json::from_value::<T>(Value::Object(one)).is_err() {
            let msg = format!(
                "{what} parameter `{k}` must be {}, got {}",
                entry.accepts,
                shown(v)
            );
            return Err(if kind_allowed(entry.accepts, v) {
                raise(msg)
            } else {
                type_error(format!("{msg} ({})", python_type(v)))
            });
        }
    }
    // Every key parses alone but not together (no configuration does this today).
    let given: Vec<&str> = params.keys().map(|k| k.as_str()).collect();
    Err(raise(format!(
        "the {what} parameters {} are invalid together",
        given.join(", ")
    )))
}

/// The serialised defaults of a configuration.
fn defaults<T: Serialize + Default>() -> PyResult<Map<String, Value>> {
    match serde_json::to_value(T::default()).map_err(|e| raise(e.to_string()))? {
        Value::Object(m) => Ok(m),
        _ => Err(raise("internal error: a configuration is not a table")),
    }
}

/// One row of `_config_keys`: `(name, accepts, default, default_text, meaning)`.
type KeyRow<'py> = (String, String, Bound<'py, PyAny>, String, String);

/// `_invdyn._config_keys(kind)`, `kind` `"lwpr"` or `"gp"`: every key of that
/// configuration as `(name, accepts, default, default_text, meaning)`, `default` the
/// value the configuration starts from (`None` where unset) and `default_text` it in
/// words.
#[pyfunction]
#[pyo3(name = "_config_keys")]
pub fn config_keys<'py>(py: Python<'py>, kind: &Bound<'py, PyAny>) -> PyResult<Vec<KeyRow<'py>>> {
    let kind = crate::convert::string("kind", kind, "\"lwpr\", \"gp\" or \"ik\"")?;
    let (keys, defaults) = match kind.as_str() {
        "lwpr" => (LWPR_KEYS, defaults::<LwprConfig>()?),
        "gp" => (GP_KEYS, defaults::<GpConfig>()?),
        "ik" => (IK_KEYS, defaults::<invdyn_dynamics::ik::IkOptions>()?),
        k => {
            return Err(raise(format!(
                "`kind` must be \"lwpr\", \"gp\" or \"ik\", got {k:?}"
            )));
        }
    };
    keys.iter()
        .map(|k| {
            let d = defaults.get(k.name).cloned().unwrap_or(Value::Null);
            let text = if d.is_null() {
                k.unset.to_string()
            } else {
                d.to_string()
            };
            Ok((
                k.name.to_string(),
                k.accepts.to_string(),
                from_json(py, &d)?,
                text,
                k.meaning.to_string(),
            ))
        })
        .collect()
}
