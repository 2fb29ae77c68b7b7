//! The base experiment of a sweep: its definition (a shipped chapter-4 or chapter-6
//! experiment, or a file), how a sample edits it, and the bench a sample runs on.
//!
//! A sample edits the base in two ways:
//!
//! * **Before it is read**, as TOML: the sweep's `[set]` keys, the `Key` axes
//!   (`lwpr.init_D`, `gains.omega`, ...) and the trajectory's speed and amplitude, which
//!   each chapter maps onto its own keys (chapter 4: `k_c` times the speed, or the PE's
//!   `pe_w`; the figure-8's `width` and `length`, or the PE's `pe_b`, times the
//!   amplitude; chapter 6: `period` and `fast_period` divided by the speed, `amplitude`
//!   times it). The edited definition is then checked whole by its chapter, as
//!   `invdyn run` checks it.
//! * **On the bench**, after it is built: the per-joint parameter errors of the true
//!   plant the sample perturbs ([`SweepBench::sampled_plant`], with
//!   `invdyn_dynamics::Model::with_link_errors`) and the payload, attached at the base's
//!   payload site (plus the sampled offset) from the phase where that plant takes over.

use std::path::{Path, PathBuf};

use toml::Value;

use super::super::definition::{self, Kind};
use super::super::plan::RunSpec;
use super::super::rig::Rig;
use super::super::{EXPERIMENTS, ExperimentError};

/// A controller a base offers: its name, its plan, and the phase from which it runs on
/// the sampled plant (where the payload goes on).
#[derive(Debug, Clone)]
pub struct SweepRun {
    /// Name (the `controller` column).
    pub name: String,
    /// Its plan; the last phase is the one measured.
    pub spec: RunSpec,
    /// The first phase on the sampled plant.
    pub sampled_phase: usize,
}

/// What a sample runs on.
#[derive(Clone)]
pub struct SweepBench {
    /// The rig (the chapter's plants, trajectory 0 the sample's).
    pub rig: Rig,
    /// Index of the plant in `rig.plants` that the sample perturbs.
    pub sampled_plant: usize,
    /// Every controller the base offers.
    pub controllers: Vec<SweepRun>,
}

/// A base experiment.
#[derive(Debug, Clone)]
pub struct Base {
    /// Its definition as written.
    pub text: String,
    /// Its kind (chapter 4 or 6).
    pub kind: Kind,
    /// Where it came from (a shipped name or a path), for messages.
    pub origin: String,
}

fn bad(msg: impl Into<String>) -> ExperimentError {
    ExperimentError::Config(msg.into())
}

impl Base {
    /// The base `name`: a shipped experiment, or a file (relative to `dir`, the sweep
    /// file's folder, when given).
    pub fn load(name: &str, dir: Option<&Path>) -> Result<Self, ExperimentError> {
        let text = match EXPERIMENTS.iter().find(|e| e.name == name) {
            Some(e) => e.config.to_string(),
            None => {
                let p = PathBuf::from(name);
                let p = match dir {
                    Some(d) if p.is_relative() => d.join(p),
                    _ => p,
                };
                if !p.is_file() {
                    return Err(bad(format!(
                        "base `{name}` is neither a shipped experiment nor a file ({} does not exist); shipped chapter-4 and chapter-6 experiments: {}",
                        p.display(),
                        EXPERIMENTS
                            .iter()
                            .filter(|e| matches!(
                                definition::kind(e.config),
                                Ok(Kind::Ch4 | Kind::Ch6)
                            ))
                            .map(|e| e.name)
                            .collect::<Vec<_>>()
                            .join(", ")
                    )));
                }
                std::fs::read_to_string(&p)
                    .map_err(|e| bad(format!("base {}: {e}", p.display())))?
            }
        };
        let kind = definition::kind(&text).map_err(|e| bad(format!("base `{name}`: {e}")))?;
        if !matches!(kind, Kind::Ch4 | Kind::Ch6) {
            return Err(bad(format!(
                "base `{name}` is a `{}` experiment; a sweep varies a `ch4` or `ch6` one",
                kind.as_str()
            )));
        }
        Ok(Self {
            text,
            kind,
            origin: name.to_string(),
        })
    }

    /// The base definition as a TOML table.
    pub fn value(&self) -> Result<Value, ExperimentError> {
        toml::from_str(&self.text).map_err(|e| bad(format!("base `{}`: {e}", self.origin)))
    }

    /// Multiplies the trajectory's speed by `s` and its size by `a`, in the keys of the
    /// base's chapter.
    pub fn scale_trajectory(&self, v: &mut Value, s: f64, a: f64) -> Result<(), ExperimentError> {
        let traj = v
            .get_mut("trajectory")
            .and_then(Value::as_table_mut)
            .ok_or_else(|| bad(format!("base `{}` has no [trajectory]", self.origin)))?;
        let kind = traj
            .get("kind")
            .and_then(Value::as_str)
            .unwrap_or("figure8")
            .to_string();
        let mul = |t: &mut toml::Table, key: &str, f: f64, default: Option<f64>| {
            if f == 1.0 {
                return;
            }
            match t.get_mut(key) {
                Some(Value::Array(xs)) => {
                    for x in xs {
                        if let Some(n) = number(x) {
                            *x = Value::Float(n * f);
                        }
                    }
                }
                Some(x) => {
                    if let Some(n) = number(x) {
                        *x = Value::Float(n * f);
                    }
                }
                None => {
                    if let Some(d) = default {
                        t.insert(key.into(), Value::Float(d * f));
                    }
                }
            }
        };
        match (self.kind, kind.as_str()) {
            (Kind::Ch4, "pe") => {
                mul(traj, "pe_w", s, None);
                mul(traj, "pe_b", a, None);
            }
            (Kind::Ch4, _) => {
                mul(traj, "k_c", s, None);
                mul(traj, "width", a, None);
                mul(traj, "length", a, None);
            }
            _ => {
                mul(traj, "period", 1.0 / s, None);
                mul(traj, "fast_period", 1.0 / s, None);
                mul(traj, "amplitude", a, Some(1.0));
            }
        }
        Ok(())
    }

    /// The bench of an edited definition (`text`), checked whole by its chapter.
    pub fn bench(&self, text: &str, quick: bool, seed: u64) -> Result<SweepBench, ExperimentError> {
        match self.kind {
            Kind::Ch4 => super::super::ch4::sweep_bench(text, quick, seed),
            _ => super::super::ch6::sweep_bench(text, quick, seed),
        }
    }
}

fn number(v: &Value) -> Option<f64> {
    match v {
        Value::Float(f) => Some(*f),
        Value::Integer(i) => Some(*i as f64),
        _ => None,
    }
}

/// Sets `path` (`table.key`, `table.key[i]`, nested tables) in `root` to `value`. A
/// number replacing an integer is rounded (and must be whole within 1e-9, unless
/// `round`); a number set on an array of numbers without an index sets every element.
pub fn set_key(root: &mut Value, path: &str, value: Value) -> Result<(), ExperimentError> {
    let parts: Vec<&str> = path.split('.').collect();
    if parts.iter().any(|p| p.is_empty()) {
        return Err(bad(format!("key `{path}`: empty part")));
    }
    let mut cur = root;
    for (k, part) in parts.iter().enumerate() {
        let last = k + 1 == parts.len();
        let (name, index) = match part.split_once('[') {
            Some((n, rest)) => {
                let i: usize = rest
                    .strip_suffix(']')
                    .and_then(|s| s.parse().ok())
                    .ok_or_else(|| bad(format!("key `{path}`: bad index in `{part}`")))?;
                (n, Some(i))
            }
            None => (*part, None),
        };
        let table = cur
            .as_table_mut()
            .ok_or_else(|| bad(format!("key `{path}`: `{name}` is not inside a table")))?;
        if !last || index.is_some() {
            let next = if last {
                table
                    .get_mut(name)
                    .ok_or_else(|| bad(format!("key `{path}`: no `{name}` in the base")))?
            } else {
                table
                    .entry(name.to_string())
                    .or_insert_with(|| Value::Table(toml::Table::new()))
            };
            cur = match index {
                Some(i) => {
                    let arr = next
                        .as_array_mut()
                        .ok_or_else(|| bad(format!("key `{path}`: `{name}` is not an array")))?;
                    let len = arr.len();
                    arr.get_mut(i).ok_or_else(|| {
                        bad(format!("key `{path}`: `{name}` has {len} values, no [{i}]"))
                    })?
                }
                None => next,
            };
            if last {
                *cur = typed_like(cur, value, path)?;
                return Ok(());
            }
            continue;
        }
        let slot = table.entry(name.to_string()).or_insert(Value::Float(0.0));
        *slot = match (&*slot, number(&value)) {
            (Value::Array(xs), Some(_)) if xs.iter().all(|x| number(x).is_some()) => Value::Array(
                xs.iter()
                    .map(|x| typed_like(x, value.clone(), path))
                    .collect::<Result<_, _>>()?,
            ),
            _ => typed_like(slot, value, path)?,
        };
        return Ok(());
    }
    Ok(())
}

/// `value` in the type of `old`: a number replacing an integer is rounded to one.
fn typed_like(old: &Value, value: Value, path: &str) -> Result<Value, ExperimentError> {
    Ok(match (old, &value) {
        (Value::Integer(_), Value::Float(f)) => {
            let r = f.round();
            if !(r.is_finite() && r.abs() < 9.0e15) {
                return Err(bad(format!("key `{path}`: {f} is not a whole number")));
            }
            Value::Integer(r as i64)
        }
        _ => value,
    })
}
