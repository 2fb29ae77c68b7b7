//! Monte Carlo sweeps: a chapter-4 or chapter-6 experiment run over samples of the true
//! plant's parameter errors, payloads, trajectory speed and size, learner settings and
//! seeds (thesis 7.2.1: "random samples from the space of parameters in a predefined
//! 'error set' ... the resulting mean tracking error and variance could be reported").
//!
//! A sweep definition ([`definition`]) names its base experiment, the controllers
//! compared, its axes and sampler. [`SweepPlan::prepare`] checks it whole before any
//! sample runs: its own keys, the base with the `[set]` keys, the base at every axis'
//! extremes, the controllers' names, and the plant with the largest errors and payload.
//! Each sample ([`sampler`]) edits the base ([`base`]) and runs every controller
//! ([`sample_run`]); a row per (sample, controller) keeps every sampled value and the
//! metrics. Samples run on the bounded pool of [`super::pool`]; the rows depend only on
//! the definition, the sample's index and `--quick`, never on the pool, the order or the
//! backend, so a sweep split into chunks (e.g. Ray tasks) gives the same rows.

pub mod base;
pub mod definition;
pub mod run;
pub mod sample_run;
pub mod sampler;
pub mod stats;
pub mod table;

use std::path::Path;

use base::Base;
use definition::{Sweep, SweepFile, Target};
use sample_run::{CurvePoint, Row};
use sampler::Sample;

use super::progress::Progress;
use super::{ExperimentError, RunOptions, pool};

/// A shipped sweep.
pub struct ShippedSweep {
    /// Name for `invdyn sweep`.
    pub name: &'static str,
    /// One line of description.
    pub description: &'static str,
    /// The shipped TOML definition.
    pub config: &'static str,
}

/// Every shipped sweep (`experiments/sweeps/*.toml`).
pub const SWEEPS: &[ShippedSweep] = &[
    ShippedSweep {
        name: "puma-parameter-error",
        description: "Thesis 7.2.1 on the PUMA 560: per-link inertial errors in sets of 1, 5, 10, 20 %; PD, CT, ACT, LWPR",
        config: include_str!("../../../experiments/sweeps/puma-parameter-error.toml"),
    },
    ShippedSweep {
        name: "crs-payload-speed",
        description: "CRS A460: unknown payload 0-2 kg x figure-8 speed; FF and chapter 6's RBD- and gravity-initialised LWPR and SOGP",
        config: include_str!("../../../experiments/sweeps/crs-payload-speed.toml"),
    },
];

pub use run::{SweepOptions, SweepOutcome};

/// A checked sweep, ready to run: the definition, its base, its samples.
#[derive(Debug, Clone)]
pub struct SweepPlan {
    /// The checked definition.
    pub sweep: Sweep,
    /// The base experiment.
    pub base: Base,
    /// Joints of the base's controlled robot.
    pub dof: usize,
    /// Every sample.
    pub samples: Vec<Sample>,
    /// Whether the base runs with its `--quick` durations (and the sweep with its
    /// `quick_samples`).
    pub quick: bool,
    /// The definition's text.
    pub text: String,
}

fn bad(msg: impl Into<String>) -> ExperimentError {
    ExperimentError::Config(msg.into())
}

impl SweepPlan {
    /// Parses and checks a sweep definition (`dir`: the folder a relative `base` path is
    /// read from). Nothing is simulated.
    pub fn prepare(text: &str, dir: Option<&Path>, quick: bool) -> Result<Self, ExperimentError> {
        let file = SweepFile::parse(text)?;
        if file.kind != super::definition::Kind::Sweep {
            return Err(bad(format!(
                "kind `{}` is not `sweep` (run experiments with `invdyn run`)",
                file.kind.as_str()
            )));
        }
        let base = Base::load(&file.base, dir)?;
        // The base with the [set] keys: checked whole by its chapter.
        let unedited = sample_run::edited_text(&file, &base, &[], 1.0, 1.0)?;
        let bench = base
            .bench(&unedited, quick, file.seed)
            .map_err(|e| bad(format!("base `{}` with [set]: {e}", base.origin)))?;
        let dof = bench.rig.model.dof();
        let sweep = file.check(dof, quick)?;
        let offered: Vec<&str> = bench.controllers.iter().map(|c| c.name.as_str()).collect();
        for c in &sweep.file.controllers {
            if !offered.contains(&c.as_str()) {
                return Err(bad(format!(
                    "controller `{c}` is not offered by base `{}`; it offers {}",
                    base.origin,
                    offered.join(", ")
                )));
            }
        }
        check_extremes(&sweep, &base, dof, quick)?;
        let samples = sampler::samples(&sweep)?;
        Ok(Self {
            sweep,
            base,
            dof,
            samples,
            quick,
            text: text.to_string(),
        })
    }

    /// The value columns (axis by axis; per-joint axes `name_1` .. `name_n`).
    pub fn columns(&self) -> Vec<String> {
        sampler::columns(&self.sweep)
    }

    /// Runs the samples `indices` on a pool of at most `workers` threads (0: every core),
    /// calling `done` with each sample's rows as it finishes (from the worker's
    /// thread), and returns all rows and curve points in sample order.
    pub fn run_samples(
        &self,
        indices: &[usize],
        workers: usize,
        done: &(dyn Fn(&[Row], &[CurvePoint]) + Sync),
    ) -> Result<(Vec<Row>, Vec<CurvePoint>), ExperimentError> {
        if let Some(i) = indices.iter().find(|i| **i >= self.samples.len()) {
            return Err(bad(format!(
                "sample {i} does not exist: the sweep has {} samples",
                self.samples.len()
            )));
        }
        let jobs: Vec<_> = indices
            .iter()
            .map(|&i| {
                let s = &self.samples[i];
                move || {
                    let (rows, curves) =
                        sample_run::run_sample(&self.sweep, &self.base, self.dof, s, self.quick);
                    done(&rows, &curves);
                    Ok((rows, curves))
                }
            })
            .collect();
        let out = pool::with_pool_size(workers, || pool::in_parallel("a sweep sample", jobs))?;
        let mut rows = Vec::new();
        let mut curves = Vec::new();
        for (r, c) in out {
            rows.extend(r);
            curves.extend(c);
        }
        Ok((rows, curves))
    }

    /// A progress display of the sweep's samples.
    pub(crate) fn progress(&self, opts: &RunOptions, total: u64) -> Progress {
        Progress::from_options(opts, total, "samples")
    }
}

/// The base at every axis' extremes (one axis at a time), and the sampled plant with
/// every group's largest and smallest errors and the largest payload: a definition
/// that can only fail is refused before any sample runs.
fn check_extremes(
    sweep: &Sweep,
    base: &Base,
    dof: usize,
    quick: bool,
) -> Result<(), ExperimentError> {
    let neutral: Vec<f64> = sweep
        .axes
        .iter()
        .flat_map(|a| {
            let v = match a.target {
                Target::Speed | Target::Amplitude | Target::ErrorScale => 1.0,
                Target::Key(_) | Target::Seed => a.distribution.range().0,
                _ => 0.0,
            };
            std::iter::repeat_n(v, a.width)
        })
        .collect();
    let mut col = 0;
    for a in &sweep.axes {
        let (lo, hi) = a.distribution.range();
        let which = matches!(a.target, Target::Key(_) | Target::Speed | Target::Amplitude);
        if which {
            for x in [lo, hi] {
                let mut v = neutral.clone();
                v[col..col + a.width].fill(x);
                sample_run::sample_bench(sweep, base, dof, &v, quick, sweep.file.seed)
                    .map_err(|e| bad(format!("axis `{}` at {x}: {e}", a.name)))?;
            }
        }
        col += a.width;
    }
    // The plant at the extremes of every error and payload axis together.
    let scale = sweep
        .axes
        .iter()
        .find(|a| a.target == Target::ErrorScale)
        .map_or(1.0, |a| a.distribution.range().1);
    for end in [0, 1] {
        let mut v = neutral.clone();
        let mut col = 0;
        for a in &sweep.axes {
            let (lo, hi) = a.distribution.range();
            match a.target {
                Target::PlantGroup(_) => {
                    let x = if end == 0 { lo.min(0.0) } else { hi.max(0.0) };
                    // Scaled as the sample scales it, kept above -1 where the scale
                    // would not take it there.
                    v[col..col + a.width].fill(x);
                }
                Target::ErrorScale => v[col] = scale,
                Target::PayloadMass => v[col] = hi,
                _ => {}
            }
            col += a.width;
        }
        if sweep
            .axes
            .iter()
            .any(|a| matches!(a.target, Target::PlantGroup(_) | Target::PayloadMass))
        {
            sample_run::sample_bench(sweep, base, dof, &v, quick, sweep.file.seed).map_err(
                |e| {
                    bad(format!(
                        "the plant with the {} errors and the largest payload: {e}",
                        ["smallest", "largest"][end]
                    ))
                },
            )?;
        }
    }
    Ok(())
}
