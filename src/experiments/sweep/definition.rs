//! The TOML definition of a sweep: a base experiment, the controllers compared, the
//! axes sampled, how many samples and how they are drawn, and what is kept.
//!
//! ```toml
//! kind = "sweep"
//! name = "puma-parameter-error"
//! base = "ch4-sim3"              # a shipped ch4 / ch6 experiment, or a path to one
//! controllers = ["PD", "CT", "ACT", "LWPR"]
//! sampler = "latin-hypercube"    # random | latin-hypercube | grid
//! samples = 400
//! seed = 1
//!
//! [set]                           # keys of the base definition, set for every sample
//! "durations.act" = 20.0
//!
//! [[axis]]
//! name = "error_set"
//! target = "plant.error_scale"   # multiplies every plant.<group> error
//! grid = [0.01, 0.05, 0.10, 0.20]
//!
//! [[axis]]
//! name = "mass"
//! target = "plant.masses"        # one independent error per joint
//! uniform = [-1.0, 1.0]
//!
//! [metrics]
//! curves = false                  # per-cycle joint errors in curves.parquet
//! ```
//!
//! Every key is checked before a sample runs; the reference is `docs/sweeps.md`.

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};

use super::super::ExperimentError;
use super::super::definition::Kind;

/// Samples a sweep may have at most (a grid's product included).
pub const MAX_SAMPLES: usize = 1_000_000;
/// Axes a sweep may have at most.
pub const MAX_AXES: usize = 64;
/// Values a grid axis may have at most.
pub const MAX_GRID: usize = 10_000;
/// A normal axis is truncated at this many standard deviations.
pub const NORMAL_TRUNCATION_SD: f64 = 4.0;

/// The parameter groups of `plant.<group>` axes (see `invdyn_dynamics::LinkErrors`).
pub const PLANT_GROUPS: [&str; 5] = [
    "masses",
    "centres_of_mass",
    "inertias",
    "friction",
    "rotor_inertia",
];

/// How the samples are drawn.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum Sampler {
    /// Every dimension drawn independently.
    #[default]
    Random,
    /// Latin hypercube: each dimension's `[0, 1)` cut into `samples` strata, each
    /// stratum used once, in an independent random order per dimension.
    LatinHypercube,
    /// The Cartesian product of every axis' grid (every axis must be a grid), repeated
    /// `repeats` times with fresh seeds.
    Grid,
}

/// What an axis varies.
#[derive(Debug, Clone, PartialEq)]
pub enum Target {
    /// The relative error of one parameter group of the true plant, per joint
    /// (`per_joint`, the default) or one error for every joint.
    PlantGroup(&'static str),
    /// Multiplies every `plant.<group>` error: the "error set" of thesis 7.2.1.
    ErrorScale,
    /// The payload's mass, kg, attached from the first tick.
    PayloadMass,
    /// The payload's offset from the base's payload site along x, y or z, m.
    PayloadOffset(usize),
    /// Multiplies the trajectory's speed (its frequencies; its periods divide).
    Speed,
    /// Multiplies the trajectory's size (figure-8 width and length; PE amplitudes).
    Amplitude,
    /// The runs' seed (rounded to a whole number).
    Seed,
    /// A key of the base definition (`lwpr.init_D`, `gp.capacity`, `gains.omega`).
    Key(String),
}

impl Target {
    /// Parses an axis' `target`.
    pub fn parse(s: &str) -> Result<Self, String> {
        if let Some(g) = s.strip_prefix("plant.") {
            if g == "error_scale" {
                return Ok(Target::ErrorScale);
            }
            return PLANT_GROUPS
                .iter()
                .find(|p| **p == g)
                .map(|p| Target::PlantGroup(p))
                .ok_or_else(|| {
                    format!(
                        "`{s}`: plant targets are plant.error_scale and plant.<group> with <group> one of {}",
                        PLANT_GROUPS.join(", ")
                    )
                });
        }
        Ok(match s {
            "payload.mass" => Target::PayloadMass,
            "payload.x" => Target::PayloadOffset(0),
            "payload.y" => Target::PayloadOffset(1),
            "payload.z" => Target::PayloadOffset(2),
            "trajectory.speed" => Target::Speed,
            "trajectory.amplitude" => Target::Amplitude,
            "seed" => Target::Seed,
            _ if s.starts_with("payload.") => {
                return Err(format!(
                    "`{s}`: payload targets are payload.mass, payload.x, payload.y, payload.z"
                ));
            }
            _ if s.is_empty() => return Err("an axis needs a `target`".into()),
            _ => Target::Key(s.to_string()),
        })
    }
}

/// An axis as written in the TOML file.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AxisSpec {
    /// Column name in the results (per-joint axes get `_1` .. `_n`).
    pub name: String,
    /// What it varies (see [`Target::parse`]).
    pub target: String,
    /// Uniform on `[low, high]`.
    #[serde(default)]
    pub uniform: Option<[f64; 2]>,
    /// Log-uniform on `[low, high]`, `0 < low`.
    #[serde(default)]
    pub log_uniform: Option<[f64; 2]>,
    /// Normal `[mean, sd]`, truncated at [`NORMAL_TRUNCATION_SD`] standard deviations.
    #[serde(default)]
    pub normal: Option<[f64; 2]>,
    /// One of these values.
    #[serde(default)]
    pub grid: Option<Vec<f64>>,
    /// `plant.<group>` axes: one independent value per joint (default `true`) or one
    /// value for every joint.
    #[serde(default)]
    pub per_joint: Option<bool>,
}

/// What a sweep keeps besides one row per (sample, controller).
#[derive(Debug, Clone, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MetricsSpec {
    /// Per-cycle joint errors of every run (`curves.parquet`, one row per cycle).
    #[serde(default)]
    pub curves: bool,
    /// Bins of each continuous axis in the summary (grid axes: one bin per value).
    #[serde(default)]
    pub bins: Option<usize>,
}

/// A sweep definition as written.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SweepFile {
    /// Always `sweep`.
    pub kind: Kind,
    /// Sweep name.
    pub name: String,
    /// One line saying what the sweep studies.
    #[serde(default)]
    pub description: String,
    /// The base experiment: a shipped name or a path (relative to the sweep file).
    pub base: String,
    /// The controllers compared (names the base offers).
    pub controllers: Vec<String>,
    /// How the samples are drawn.
    #[serde(default)]
    pub sampler: Sampler,
    /// Samples (random, Latin hypercube); a grid has its product times `repeats`.
    #[serde(default)]
    pub samples: Option<usize>,
    /// Grid: repetitions of the product, each with its own seeds.
    #[serde(default)]
    pub repeats: Option<usize>,
    /// Seed of the sampler and, plus the sample's index, of every run.
    #[serde(default)]
    pub seed: u64,
    /// Samples of `--quick` (random, Latin hypercube; a grid keeps its product and one
    /// repeat). The base runs with its own `--quick` durations then.
    #[serde(default)]
    pub quick_samples: Option<usize>,
    /// Base-definition keys set for every sample (`"durations.act" = 20.0`).
    #[serde(default)]
    pub set: BTreeMap<String, toml::Value>,
    /// The axes.
    #[serde(default)]
    pub axis: Vec<AxisSpec>,
    /// What is kept.
    #[serde(default)]
    pub metrics: MetricsSpec,
}

/// A distribution of an axis.
#[derive(Debug, Clone, PartialEq)]
pub enum Distribution {
    /// Uniform on `[low, high]`.
    Uniform(f64, f64),
    /// Log-uniform on `[low, high]`.
    LogUniform(f64, f64),
    /// Normal, truncated at ±[`NORMAL_TRUNCATION_SD`] sd.
    Normal(f64, f64),
    /// One of the values.
    Grid(Vec<f64>),
}

impl Distribution {
    /// The value at `u` in `[0, 1)`: the inverse of the distribution's CDF (a grid's
    /// value `floor(u k)`).
    pub fn at(&self, u: f64) -> f64 {
        match self {
            Distribution::Uniform(lo, hi) => lo + u * (hi - lo),
            Distribution::LogUniform(lo, hi) => (lo.ln() + u * (hi.ln() - lo.ln())).exp(),
            Distribution::Normal(mean, sd) => {
                use statrs::distribution::{ContinuousCDF, Normal};
                let std = Normal::standard();
                let edge = std.cdf(-NORMAL_TRUNCATION_SD);
                let p = edge + u * (1.0 - 2.0 * edge);
                mean + sd * std.inverse_cdf(p)
            }
            Distribution::Grid(v) => v[((u * v.len() as f64) as usize).min(v.len() - 1)],
        }
    }

    /// The smallest and largest value it gives.
    pub fn range(&self) -> (f64, f64) {
        match self {
            Distribution::Uniform(lo, hi) | Distribution::LogUniform(lo, hi) => (*lo, *hi),
            Distribution::Normal(m, sd) => {
                (m - NORMAL_TRUNCATION_SD * sd, m + NORMAL_TRUNCATION_SD * sd)
            }
            Distribution::Grid(v) => v
                .iter()
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| {
                    (a.min(*x), b.max(*x))
                }),
        }
    }
}

/// A checked axis.
#[derive(Debug, Clone, PartialEq)]
pub struct Axis {
    /// Column name.
    pub name: String,
    /// What it varies.
    pub target: Target,
    /// Its distribution.
    pub distribution: Distribution,
    /// Dimensions it draws: the joints of a per-joint axis, else 1.
    pub width: usize,
}

impl Axis {
    /// The result columns of the axis: `name`, or `name_1` .. `name_n`.
    pub fn columns(&self) -> Vec<String> {
        if self.width == 1 {
            vec![self.name.clone()]
        } else {
            (1..=self.width)
                .map(|j| format!("{}_{j}", self.name))
                .collect()
        }
    }
}

fn bad(msg: impl Into<String>) -> ExperimentError {
    ExperimentError::Config(msg.into())
}

/// A finite number, or an error naming the key.
fn finite(key: &str, v: f64) -> Result<f64, ExperimentError> {
    if v.is_finite() {
        Ok(v)
    } else {
        Err(bad(format!("`{key}` must be finite, got {v}")))
    }
}

impl AxisSpec {
    /// The axis, checked on its own (`dof`: joints of the base's robot).
    pub fn check(&self, i: usize, dof: usize) -> Result<Axis, ExperimentError> {
        let at = format!("axis[{i}]");
        if self.name.is_empty()
            || !self
                .name
                .chars()
                .all(|c| c.is_ascii_alphanumeric() || c == '_')
        {
            return Err(bad(format!(
                "`{at}.name` = {:?}: a column name of letters, digits and `_`",
                self.name
            )));
        }
        let target = Target::parse(&self.target).map_err(|e| bad(format!("`{at}.target` {e}")))?;
        let given = [
            self.uniform.map(|[a, b]| Distribution::Uniform(a, b)),
            self.log_uniform
                .map(|[a, b]| Distribution::LogUniform(a, b)),
            self.normal.map(|[m, s]| Distribution::Normal(m, s)),
            self.grid.clone().map(Distribution::Grid),
        ];
        let mut given = given.into_iter().flatten();
        let distribution = given.next().ok_or_else(|| {
            bad(format!(
                "`{at}` ({}) needs one of `uniform = [low, high]`, `log_uniform = [low, high]`, `normal = [mean, sd]`, `grid = [values]`",
                self.name
            ))
        })?;
        if given.next().is_some() {
            return Err(bad(format!(
                "`{at}` ({}) has more than one of uniform, log_uniform, normal, grid",
                self.name
            )));
        }
        match &distribution {
            Distribution::Uniform(lo, hi) => {
                finite(&format!("{at}.uniform[0]"), *lo)?;
                finite(&format!("{at}.uniform[1]"), *hi)?;
                if lo > hi {
                    return Err(bad(format!("`{at}.uniform`: low {lo} is above high {hi}")));
                }
            }
            Distribution::LogUniform(lo, hi) => {
                finite(&format!("{at}.log_uniform[0]"), *lo)?;
                finite(&format!("{at}.log_uniform[1]"), *hi)?;
                if !(*lo > 0.0 && lo <= hi) {
                    return Err(bad(format!(
                        "`{at}.log_uniform`: needs 0 < low <= high, got [{lo}, {hi}]"
                    )));
                }
            }
            Distribution::Normal(m, s) => {
                finite(&format!("{at}.normal[0]"), *m)?;
                finite(&format!("{at}.normal[1]"), *s)?;
                if *s < 0.0 {
                    return Err(bad(format!("`{at}.normal`: sd must be >= 0, got {s}")));
                }
            }
            Distribution::Grid(v) => {
                if v.is_empty() || v.len() > MAX_GRID {
                    return Err(bad(format!(
                        "`{at}.grid` has {} values; 1 to {MAX_GRID} are allowed",
                        v.len()
                    )));
                }
                for (k, x) in v.iter().enumerate() {
                    finite(&format!("{at}.grid[{k}]"), *x)?;
                }
            }
        }
        let (lo, hi) = distribution.range();
        if !(lo.is_finite() && hi.is_finite() && (hi - lo).is_finite()) {
            return Err(bad(format!(
                "`{at}` ({}) spans [{lo}, {hi}]: its values and their range must be finite numbers",
                self.name
            )));
        }
        let need = |ok: bool, what: &str| {
            if ok {
                Ok(())
            } else {
                Err(bad(format!(
                    "`{at}` ({}) gives values in [{lo}, {hi}]; {} {what}",
                    self.name, self.target
                )))
            }
        };
        match &target {
            // Checked with the error scale by `SweepFile::check`.
            Target::PlantGroup(_) => {}
            Target::ErrorScale => need(lo >= 0.0, "must be >= 0")?,
            Target::PayloadMass => need(lo >= 0.0, "must be >= 0 kg")?,
            Target::Speed | Target::Amplitude => need(lo > 0.0, "must be > 0")?,
            Target::Seed => need(
                lo >= 0.0 && hi <= 2f64.powi(53),
                "must be whole numbers in [0, 2^53]",
            )?,
            Target::PayloadOffset(_) | Target::Key(_) => {}
        }
        if self.per_joint.is_some() && !matches!(target, Target::PlantGroup(_)) {
            return Err(bad(format!(
                "`{at}.per_joint` applies to plant.<group> axes only, not {}",
                self.target
            )));
        }
        let width = match target {
            Target::PlantGroup(_) if self.per_joint.unwrap_or(true) => dof,
            _ => 1,
        };
        Ok(Axis {
            name: self.name.clone(),
            target,
            distribution,
            width,
        })
    }
}

/// A checked sweep (without its base, which [`super::base`] checks).
#[derive(Debug, Clone)]
pub struct Sweep {
    /// The file as written.
    pub file: SweepFile,
    /// Its axes, checked.
    pub axes: Vec<Axis>,
    /// Samples to run.
    pub samples: usize,
}

impl SweepFile {
    /// Parses a sweep definition (no checks beyond the types of its keys).
    pub fn parse(text: &str) -> Result<Self, ExperimentError> {
        toml::from_str(text).map_err(|e| bad(format!("sweep: {e}")))
    }

    /// Checks the definition's own keys for a base robot of `dof` joints (`quick`: the
    /// `--quick` sample count).
    pub fn check(&self, dof: usize, quick: bool) -> Result<Sweep, ExperimentError> {
        if self.kind != Kind::Sweep {
            return Err(bad(format!("kind `{}` is not `sweep`", self.kind.as_str())));
        }
        if self.controllers.is_empty() {
            return Err(bad("`controllers` is empty: name at least one"));
        }
        for (i, c) in self.controllers.iter().enumerate() {
            if self.controllers[..i].contains(c) {
                return Err(bad(format!("`controllers` names `{c}` twice")));
            }
        }
        if self.axis.len() > MAX_AXES {
            return Err(bad(format!(
                "{} axes; at most {MAX_AXES} are allowed",
                self.axis.len()
            )));
        }
        let axes = self
            .axis
            .iter()
            .enumerate()
            .map(|(i, a)| a.check(i, dof))
            .collect::<Result<Vec<_>, _>>()?;
        let mut names: Vec<String> = Vec::new();
        for a in &axes {
            for c in a.columns() {
                if names.contains(&c) || RESERVED.contains(&c.as_str()) {
                    return Err(bad(format!(
                        "column `{c}` (axis `{}`) is used twice or reserved (reserved: {})",
                        a.name,
                        RESERVED.join(", ")
                    )));
                }
                names.push(c);
            }
        }
        for (i, a) in axes.iter().enumerate() {
            if axes[..i].iter().any(|b| b.target == a.target) {
                return Err(bad(format!("two axes vary `{}`", self.axis[i].target)));
            }
            if let Target::Key(k) = &a.target
                && self.set.contains_key(k)
            {
                return Err(bad(format!("`{k}` is both in [set] and an axis target")));
            }
        }
        let scale = axes
            .iter()
            .find(|a| a.target == Target::ErrorScale)
            .map_or(1.0, |a| a.distribution.range().1);
        for (i, a) in axes.iter().enumerate() {
            let (lo, _) = a.distribution.range();
            if matches!(a.target, Target::PlantGroup(_)) && lo * scale <= -1.0 {
                return Err(bad(format!(
                    "`axis[{i}]` ({}) gives errors down to {} (times the error scale {scale}); errors must be > -1",
                    a.name,
                    lo * scale
                )));
            }
        }
        if axes.iter().any(|a| a.target == Target::ErrorScale)
            && !axes
                .iter()
                .any(|a| matches!(a.target, Target::PlantGroup(_)))
        {
            return Err(bad(
                "plant.error_scale scales plant.<group> errors, but no axis has a plant.<group> target",
            ));
        }
        let samples = match self.sampler {
            Sampler::Grid => {
                if self.samples.is_some() || self.quick_samples.is_some() {
                    return Err(bad(
                        "a grid sweep has the product of its grids (times `repeats`): leave out `samples` and `quick_samples`",
                    ));
                }
                let mut n: usize = 1;
                for a in &axes {
                    let Distribution::Grid(v) = &a.distribution else {
                        return Err(bad(format!(
                            "sampler `grid` needs every axis to be a grid; `{}` is not",
                            a.name
                        )));
                    };
                    for _ in 0..a.width {
                        n = n
                            .checked_mul(v.len())
                            .filter(|n| *n <= MAX_SAMPLES)
                            .ok_or_else(|| {
                                bad(format!("the grid has more than {MAX_SAMPLES} points"))
                            })?;
                    }
                }
                let repeats = if quick { 1 } else { self.repeats.unwrap_or(1) };
                if repeats == 0 {
                    return Err(bad("`repeats` must be at least 1"));
                }
                n.checked_mul(repeats)
                    .filter(|n| *n <= MAX_SAMPLES)
                    .ok_or_else(|| bad(format!("more than {MAX_SAMPLES} samples")))?
            }
            _ => {
                if self.repeats.is_some() {
                    return Err(bad("`repeats` is for sampler `grid`"));
                }
                let n = if quick {
                    self.quick_samples.or(self.samples)
                } else {
                    self.samples
                }
                .ok_or_else(|| {
                    bad(format!(
                        "sampler `{}` needs `samples`",
                        match self.sampler {
                            Sampler::Random => "random",
                            _ => "latin-hypercube",
                        }
                    ))
                })?;
                if n == 0 || n > MAX_SAMPLES {
                    return Err(bad(format!(
                        "`samples` = {n}; 1 to {MAX_SAMPLES} are allowed"
                    )));
                }
                n
            }
        };
        if let Some(b) = self.metrics.bins
            && !(1..=100).contains(&b)
        {
            return Err(bad(format!("`metrics.bins` = {b}; 1 to 100 are allowed")));
        }
        Ok(Sweep {
            file: self.clone(),
            axes,
            samples,
        })
    }
}

/// Column names every row has (an axis may not take them).
pub const RESERVED: [&str; 4] = ["sample", "controller", "seed", "status"];
