//! The thesis' experiments as headless runs: each regenerates one table and reports it
//! with the thesis' own numbers beside ours.
//!
//! An experiment is defined by a TOML file shipped with the crate (`experiments/*.toml`,
//! embedded): robot, plant perturbations, trajectory, controllers, learners, rates and
//! durations. `invdyn run NAME --config FILE` runs an edited copy. `--quick` divides
//! every duration by the file's `quick_divisor` (for tests); the seed feeds every random
//! part. With `--out DIR` a run writes `summary.json` (every number of the table, the
//! settings, the seed, the tick statistics; wall-clock figures only under `timing`),
//! `table.md` and an MCAP log of its last evaluation.

pub mod ch4;
pub mod ch5;
pub mod closed_loop;
pub mod report;
pub mod setup;

use std::path::{Path, PathBuf};

use serde_json::Value;

pub use report::{Row, Table};

/// What can go wrong in an experiment.
#[derive(Debug, thiserror::Error)]
pub enum ExperimentError {
    /// No experiment has that name.
    #[error("unknown experiment `{name}` (known: {known})")]
    Unknown {
        /// The name asked for.
        name: String,
        /// The shipped names.
        known: String,
    },
    /// The configuration is invalid.
    #[error("config: {0}")]
    Config(String),
    /// A part of the stack refused.
    #[error("{part}: {message}")]
    Failed {
        /// Which part (dynamics, sim, controller, learner, io).
        part: &'static str,
        /// Its message.
        message: String,
    },
}

impl ExperimentError {
    pub(crate) fn sim(e: invdyn_sim::SimError) -> Self {
        Self::Failed {
            part: "sim",
            message: e.to_string(),
        }
    }
    pub(crate) fn dynamics(e: invdyn_dynamics::DynamicsError) -> Self {
        Self::Failed {
            part: "dynamics",
            message: e.to_string(),
        }
    }
    pub(crate) fn control(e: invdyn_controller::ControlError) -> Self {
        Self::Failed {
            part: "controller",
            message: e.to_string(),
        }
    }
    pub(crate) fn learner(e: impl std::fmt::Display) -> Self {
        Self::Failed {
            part: "learner",
            message: e.to_string(),
        }
    }
    pub(crate) fn io(e: impl std::fmt::Display) -> Self {
        Self::Failed {
            part: "io",
            message: e.to_string(),
        }
    }
}

/// How to run an experiment.
#[derive(Debug, Clone, Default)]
pub struct RunOptions {
    /// Shorten every duration (for tests).
    pub quick: bool,
    /// Seed of the random parts.
    pub seed: u64,
    /// Where to write the summary, table and log.
    pub out: Option<PathBuf>,
    /// A replacement configuration file.
    pub config: Option<PathBuf>,
    /// Show progress on stderr.
    pub progress: bool,
    /// Repeat over this many seeds (`seed`, `seed + 1`, ...) in parallel and report
    /// mean +- sd (0 or 1: a single run).
    pub seeds: usize,
}

/// The result of a run.
#[derive(Debug, Clone)]
pub struct Outcome {
    /// The table, ours beside the thesis'.
    pub table: Table,
    /// The JSON summary (deterministic given the seed, apart from `timing`).
    pub summary: Value,
    /// The log written, if any.
    pub log_path: Option<PathBuf>,
}

/// A shipped experiment.
pub struct Experiment {
    /// Name for `invdyn run`.
    pub name: &'static str,
    /// One line of description.
    pub description: &'static str,
    /// The shipped TOML definition.
    pub config: &'static str,
}

/// Every shipped experiment.
pub const EXPERIMENTS: &[Experiment] = &[
    Experiment {
        name: "ch4-sim1",
        description: "Table 4.1: PUMA 560 figure-8 at 0.25 and 0.3 Hz; PD, CT and LWPR trained 60 s / 180 s",
        config: include_str!("../../experiments/ch4-sim1.toml"),
    },
    Experiment {
        name: "ch4-sim2",
        description: "Table 4.2: unknown payloads of +0.5 and +1 kg; PD, CT, ACT after 30 s, LWPR after +30 s",
        config: include_str!("../../experiments/ch4-sim2.toml"),
    },
    Experiment {
        name: "ch4-sim3",
        description: "Table 4.3: +1 % and +5 % error in every mass, COM and inertia; PD, CT, ACT and LWPR after 40 s",
        config: include_str!("../../experiments/ch4-sim3.toml"),
    },
    Experiment {
        name: "ch4-sim4",
        description: "Table 4.4: PE trajectory with friction and parameter error; ACT with partial and full friction, LWPR 240 s and motor babbling",
        config: include_str!("../../experiments/ch4-sim4.toml"),
    },
    Experiment {
        name: "ch5-full-prior",
        description: "Table 5.1: asterisk with friction; LWPR, SPGP, SOGP initialised by the RBD model (10 % error), thesis rates and 1 kHz",
        config: include_str!("../../experiments/ch5-full-prior.toml"),
    },
    Experiment {
        name: "ch5-gravity-prior",
        description: "Table 5.2: the same with only the gravity vector as prior; also no-prior runs",
        config: include_str!("../../experiments/ch5-gravity-prior.toml"),
    },
    Experiment {
        name: "ch4-generalisation",
        description: "Section 4.3: LWPR trained at 0.25 Hz, evaluated at higher speed, heavier payloads, larger parameter errors",
        config: include_str!("../../experiments/ch4-generalisation.toml"),
    },
];

/// Runs an experiment by name.
pub fn run(name: &str, opts: &RunOptions) -> Result<Outcome, ExperimentError> {
    let exp =
        EXPERIMENTS
            .iter()
            .find(|e| e.name == name)
            .ok_or_else(|| ExperimentError::Unknown {
                name: name.to_string(),
                known: EXPERIMENTS
                    .iter()
                    .map(|e| e.name)
                    .collect::<Vec<_>>()
                    .join(", "),
            })?;
    let text = match &opts.config {
        Some(p) => std::fs::read_to_string(p)
            .map_err(|e| ExperimentError::Config(format!("{}: {e}", p.display())))?,
        None => exp.config.to_string(),
    };
    let outcome = if opts.seeds > 1 {
        over_seeds(&text, opts)?
    } else {
        dispatch(&text, opts)?
    };
    if let Some(dir) = &opts.out {
        write_outputs(dir, &outcome)?;
    }
    Ok(outcome)
}

/// Chapter-5 definitions carry a `prior` key; the others are chapter 4's.
fn dispatch(text: &str, opts: &RunOptions) -> Result<Outcome, ExperimentError> {
    let value: toml::Value =
        toml::from_str(text).map_err(|e| ExperimentError::Config(e.to_string()))?;
    if value.get("prior").is_some() {
        ch5::run(text, opts)
    } else {
        ch4::run(text, opts)
    }
}

/// Runs `opts.seeds` copies with consecutive seeds on parallel threads and reports the
/// mean and standard deviation of every cell.
fn over_seeds(text: &str, opts: &RunOptions) -> Result<Outcome, ExperimentError> {
    let k = opts.seeds;
    let results: Vec<Result<Outcome, ExperimentError>> = std::thread::scope(|s| {
        let handles: Vec<_> = (0..k)
            .map(|i| {
                let o = RunOptions {
                    seed: opts.seed + i as u64,
                    out: None,
                    progress: false,
                    seeds: 1,
                    ..opts.clone()
                };
                s.spawn(move || dispatch(text, &o))
            })
            .collect();
        handles
            .into_iter()
            .map(|h| {
                h.join().unwrap_or_else(|_| {
                    Err(ExperimentError::Config("a seed's run panicked".into()))
                })
            })
            .collect()
    });
    let runs: Vec<Outcome> = results.into_iter().collect::<Result<_, _>>()?;
    let mut table = runs[0].table.clone();
    for (r, row) in table.rows.iter_mut().enumerate() {
        row.sd = vec![None; row.ours.len()];
        for c in 0..row.ours.len() {
            let v: Vec<f64> = runs
                .iter()
                .filter_map(|o| o.table.rows[r].ours[c])
                .collect();
            if v.len() == runs.len() {
                let mean = v.iter().sum::<f64>() / v.len() as f64;
                let var = v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (v.len() - 1) as f64;
                row.ours[c] = Some(mean);
                row.sd[c] = Some(var.sqrt());
            }
        }
    }
    let mut summary = runs[0].summary.clone();
    summary["seeds"] = serde_json::json!((0..k).map(|i| opts.seed + i as u64).collect::<Vec<_>>());
    summary["table"] = serde_json::to_value(&table).map_err(ExperimentError::io)?;
    summary["per_seed_tables"] =
        serde_json::to_value(runs.iter().map(|o| &o.table).collect::<Vec<_>>())
            .map_err(ExperimentError::io)?;
    Ok(Outcome {
        table,
        summary,
        log_path: None,
    })
}

fn write_outputs(dir: &Path, o: &Outcome) -> Result<(), ExperimentError> {
    std::fs::create_dir_all(dir).map_err(ExperimentError::io)?;
    let summary = serde_json::to_string_pretty(&o.summary).map_err(ExperimentError::io)?;
    std::fs::write(dir.join("summary.json"), summary).map_err(ExperimentError::io)?;
    let mut md = o.table.to_markdown();
    if let Some(notes) = o.summary["notes"].as_array() {
        md.push_str("\nNotes:\n\n");
        for n in notes {
            md.push_str(&format!("- {}\n", n.as_str().unwrap_or_default()));
        }
    }
    let dis = o.table.disagreements();
    md.push_str(&format!(
        "\nClaims of the thesis (orderings of its rows) that these figures do not reproduce: {}\n\n",
        dis.len()
    ));
    for d in &dis {
        md.push_str(&format!("- {d}\n"));
    }
    std::fs::write(dir.join("table.md"), md).map_err(ExperimentError::io)?;
    Ok(())
}
