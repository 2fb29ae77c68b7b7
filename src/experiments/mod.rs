//! The thesis' experiments as headless runs: each regenerates one table and reports it
//! with the thesis' own numbers beside ours.
//!
//! An experiment is defined by a TOML file shipped with the crate (`experiments/*.toml`,
//! embedded), in one format for every chapter ([`definition`]; the reference is
//! `docs/experiments.md`): its `kind` picks the runner, its sections give the robot, what
//! the controllers know, the plant's perturbations, trajectory, gains, rates, durations
//! and learners. Every chapter writes its protocol as runs made of phases
//! ([`plan`]) over a shared set-up ([`rig`]), carried out by one runner ([`runner`]).
//! `invdyn run NAME --config FILE` runs an edited copy. `--quick` divides every duration
//! by the file's `quick_divisor` (for tests); the seed feeds every random part. With
//! `--out DIR` a run writes `summary.json` (every number of the table, the settings, the
//! seed, per-run tick statistics, the invdyn version and git commit under `invdyn`;
//! wall-clock figures only under `timing`), `table.md` and an MCAP log `run.mcap`
//! ([`run_log`]: every run a segment).
//!
//! # Checks, limits and outputs
//!
//! A definition is validated whole before anything is simulated (types, ranges,
//! finiteness, what its table needs, its learner settings, and the ticks it will
//! simulate against the documented limits of [`limits`]). Parallel runs (`--seeds K`,
//! the runs of a chapter-6 experiment, the experiments of `thesis-claims`) share a pool
//! of at most `std::thread::available_parallelism()` threads ([`pool`]); `--seeds` is at
//! most [`limits::MAX_SEEDS`]. Every cell of a table must be finite, or the run fails
//! naming the row and column. The files of `--out` are written under temporary names
//! and renamed when complete, so a failing run leaves no output file behind.
//!
//! # Signals
//!
//! Besides the table, a summary may carry `signals`: a JSON object of named arrays for
//! plotting (Python's `invdyn.run(...).signals` turns each into a numpy array). Names:
//!
//! * `time`: `(N,)` seconds, the sample times of the traces below (one evaluated window;
//!   in chapter 6, of the paths' samples from the start of their cycle).
//! * `joints/desired`, `joints/<label>`: `(N, n)` desired and measured joint angles, rad.
//! * `path/desired`, `path/<label>`: `(N, 3)` desired and actual end-effector (or wrist
//!   centre) positions in the base frame, m.
//! * `cycles/<label>`: `(C, n)` RMS joint error of every cycle of the trajectory, per
//!   joint, deg (the thesis' per-cycle error curves).
//! * `task_cycles/<label>`: `(C, 3)` RMS task-space error of every cycle along x, y, z, mm.
//! * `prediction_time/points`: `(K,)` training points processed; `prediction_time/<learner>`:
//!   `(K,)` microseconds per prediction. These are wall-clock figures: the one
//!   experiment that writes them (`ch5-prediction-time`) keeps its verdicts under
//!   `timing`, and its determinism is checked with `timing` and `signals` removed.
//!
//! `<label>` is a row label of the table (or a run's name, e.g. `LWPR RBD`).

pub mod ch4;
pub mod ch5;
pub mod ch5_timing;
pub mod ch6;
pub mod ch6_runs;
pub mod claims;
pub mod closed_loop;
mod cycles;
pub mod definition;
pub mod hyper_init;
pub mod limits;
pub mod plan;
pub mod pool;
mod progress;
pub mod report;
pub mod rig;
pub mod run_log;
pub mod runner;
pub mod setup;
mod summary;
pub mod sweep;
pub mod thesis;

use std::path::{Path, PathBuf};

use serde_json::Value;

use definition::Kind;
pub use progress::{ProgressEvent, ProgressHook};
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
#[derive(Clone, Default)]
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
    /// Receives the run's progress (ticks or experiments done of the total, and what is
    /// being done), whether or not `progress` shows a bar; see [`ProgressHook`].
    pub on_progress: Option<ProgressHook>,
}

impl std::fmt::Debug for RunOptions {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("RunOptions")
            .field("quick", &self.quick)
            .field("seed", &self.seed)
            .field("out", &self.out)
            .field("config", &self.config)
            .field("progress", &self.progress)
            .field("seeds", &self.seeds)
            .field("on_progress", &self.on_progress.as_ref().map(|_| "hook"))
            .finish()
    }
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
        name: "ch5-prediction-time",
        description: "Figure 5.8: time of one prediction vs training points processed (2k..14k) for LWPR, SPGP and SOGP (M = 35)",
        config: include_str!("../../experiments/ch5-prediction-time.toml"),
    },
    Experiment {
        name: "ch6-ff-vs-ct",
        description: "Table 6.1: CRS A460 under voltage control, FF (offline derivatives) vs CT (filtered differences)",
        config: include_str!("../../experiments/ch6-ff-vs-ct.toml"),
    },
    Experiment {
        name: "ch6-init",
        description: "Tables 6.2, 6.3: LWPR and SOGP initialised by RBD, gravity and motor babbling, 50 figure-8 cycles",
        config: include_str!("../../experiments/ch6-init.toml"),
    },
    Experiment {
        name: "ch6-pd",
        description: "Section 6.3.3: PD vs RBD-initialised LWPR and SOGP, first and last cycle paths",
        config: include_str!("../../experiments/ch6-pd.toml"),
    },
    Experiment {
        name: "ch6-payload",
        description: "Tables 6.4, 6.5: unknown 1.1 and 1.6 kg payloads, then the 1.6 kg-trained models unloaded",
        config: include_str!("../../experiments/ch6-payload.toml"),
    },
    Experiment {
        name: "ch6-fast",
        description: "Tables 6.6, 6.7: T_c = 5 s after learning at T_c = 8 s, RBD and gravity initialisations",
        config: include_str!("../../experiments/ch6-fast.toml"),
    },
    Experiment {
        name: "thesis-claims",
        description: "Runs chapters 4-6 and states, claim by claim, whether our simulation reproduces the thesis' summaries",
        config: include_str!("../../experiments/thesis-claims.toml"),
    },
    Experiment {
        name: "ch4-generalisation",
        description: "Section 4.3: LWPR trained at 0.25 Hz, evaluated at higher speed, heavier payloads, larger parameter errors",
        config: include_str!("../../experiments/ch4-generalisation.toml"),
    },
];

/// Runs an experiment by name: checks the definition whole (and `opts.seeds` against
/// [`limits::MAX_SEEDS`]) before anything is simulated, runs it, refuses a table with a
/// non-finite cell, and writes the outputs of `opts.out` atomically (a failing run
/// leaves no output file, and removes the output folder if it created it).
pub fn run(name: &str, opts: &RunOptions) -> Result<Outcome, ExperimentError> {
    limits::seeds(opts.seeds)?;
    let text = match &opts.config {
        Some(p) => {
            let text = std::fs::read_to_string(p)
                .map_err(|e| ExperimentError::Config(format!("{}: {e}", p.display())))?;
            // The file must define the experiment asked for.
            let defined = definition_name(&text)
                .map_err(|e| ExperimentError::Config(format!("{}: {e}", p.display())))?;
            if defined != name {
                return Err(ExperimentError::Config(format!(
                    "{} defines the experiment `{defined}`, not `{name}`: run it with `invdyn run --config {}` (or `invdyn run {defined} --config ...`)",
                    p.display(),
                    p.display()
                )));
            }
            // A shipped experiment's edited copy keeps its kind.
            if let Some(shipped) = EXPERIMENTS.iter().find(|e| e.name == name) {
                let want = definition::kind(shipped.config)?;
                let got = definition::kind(&text)
                    .map_err(|e| ExperimentError::Config(format!("{}: {e}", p.display())))?;
                if got != want {
                    return Err(ExperimentError::Config(format!(
                        "{} has kind `{}`, but `{name}` is a `{}` experiment",
                        p.display(),
                        got.as_str(),
                        want.as_str()
                    )));
                }
            }
            text
        }
        None => EXPERIMENTS
            .iter()
            .find(|e| e.name == name)
            .ok_or_else(|| ExperimentError::Unknown {
                name: name.to_string(),
                known: EXPERIMENTS
                    .iter()
                    .map(|e| e.name)
                    .collect::<Vec<_>>()
                    .join(", "),
            })?
            .config
            .to_string(),
    };
    check(&text, opts)?;
    let created = opts.out.as_ref().filter(|d| !d.exists()).cloned();
    let result = run_checked(&text, opts);
    if result.is_err()
        && let Some(dir) = created
    {
        // Only an empty folder goes: everything in it was written atomically.
        let _ = std::fs::remove_dir(dir);
    }
    result
}

fn run_checked(text: &str, opts: &RunOptions) -> Result<Outcome, ExperimentError> {
    let mut outcome = if opts.seeds > 1 {
        over_seeds(text, opts)?
    } else {
        dispatch(text, opts)?
    };
    let checked = finite_table(&outcome.table);
    let written = checked.and_then(|()| {
        outcome.summary["invdyn"] = crate::provenance();
        match &opts.out {
            Some(dir) => write_outputs(dir, &outcome),
            None => Ok(()),
        }
    });
    if let Err(e) = written {
        if let Some(p) = &outcome.log_path {
            let _ = std::fs::remove_file(p);
        }
        return Err(e);
    }
    Ok(outcome)
}

/// Every cell of our figures (and their standard deviations) is finite.
fn finite_table(t: &Table) -> Result<(), ExperimentError> {
    for r in &t.rows {
        for (what, cells) in [("", &r.ours), (" (sd over seeds)", &r.sd)] {
            for (c, v) in cells.iter().enumerate() {
                if let Some(v) = v
                    && !v.is_finite()
                {
                    let col = t
                        .columns
                        .get(c)
                        .map_or(String::new(), |c| format!(" `{c}`"));
                    return Err(ExperimentError::Failed {
                        part: "result",
                        message: format!(
                            "row `{}`, column {}{col}{what}: the value is {v}, not a finite number",
                            r.label,
                            c + 1
                        ),
                    });
                }
            }
        }
    }
    Ok(())
}

/// The experiment a definition (TOML text) defines: its top-level `name`.
pub fn definition_name(text: &str) -> Result<String, ExperimentError> {
    let value: toml::Value =
        toml::from_str(text).map_err(|e| ExperimentError::Config(e.to_string()))?;
    match value.get("name") {
        Some(toml::Value::String(s)) => Ok(s.clone()),
        Some(other) => Err(ExperimentError::Config(format!(
            "`name` must be a string, got {other}"
        ))),
        None => Err(ExperimentError::Config(
            "the definition has no top-level `name`".into(),
        )),
    }
}

/// Checks a definition (TOML text) whole, as `run` does before simulating anything:
/// types, ranges, finiteness, consistency, learner settings and the simulated ticks
/// against [`limits`].
pub fn check(text: &str, opts: &RunOptions) -> Result<(), ExperimentError> {
    limits::seeds(opts.seeds)?;
    match definition::kind(text)? {
        Kind::Ch4 => ch4::check(text, opts),
        Kind::Ch5 => ch5::check(text, opts),
        Kind::PredictionTime => ch5_timing::check(text, opts),
        Kind::Ch6 => ch6::check(text, opts),
        Kind::Claims => claims::check(text),
        Kind::Sweep => Err(sweep_is_not_run()),
    }
}

/// A sweep definition given to `invdyn run`.
fn sweep_is_not_run() -> ExperimentError {
    ExperimentError::Config(
        "this is a sweep definition (kind = \"sweep\"): run it with `invdyn sweep FILE`".into(),
    )
}

fn dispatch(text: &str, opts: &RunOptions) -> Result<Outcome, ExperimentError> {
    match definition::kind(text)? {
        Kind::Ch4 => ch4::run(text, opts),
        Kind::Ch5 => ch5::run(text, opts),
        Kind::PredictionTime => ch5_timing::run(text, opts),
        Kind::Ch6 => ch6::run(text, opts),
        Kind::Claims => claims::run(text, opts),
        Kind::Sweep => Err(sweep_is_not_run()),
    }
}

/// Runs `opts.seeds` copies with consecutive seeds on the bounded pool of [`pool`] and
/// reports the mean and standard deviation of every cell (the summary and the MCAP log
/// are the first seed's; the others keep only their tables).
fn over_seeds(text: &str, opts: &RunOptions) -> Result<Outcome, ExperimentError> {
    let k = opts.seeds;
    let jobs: Vec<_> = (0..k)
        .map(|i| {
            // The first seed's run writes the MCAP log.
            let o = RunOptions {
                seed: opts.seed.wrapping_add(i as u64),
                out: if i == 0 { opts.out.clone() } else { None },
                progress: false,
                on_progress: None,
                seeds: 1,
                ..opts.clone()
            };
            move || {
                let mut out = dispatch(text, &o)?;
                if i > 0 {
                    out.summary = Value::Null;
                }
                Ok(out)
            }
        })
        .collect();
    let runs: Vec<Outcome> = pool::in_parallel("a seed's run", jobs)?;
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
    summary["seeds"] = serde_json::json!(
        (0..k)
            .map(|i| opts.seed.wrapping_add(i as u64))
            .collect::<Vec<_>>()
    );
    summary["table"] = serde_json::to_value(&table).map_err(ExperimentError::io)?;
    summary["per_seed_tables"] =
        serde_json::to_value(runs.iter().map(|o| &o.table).collect::<Vec<_>>())
            .map_err(ExperimentError::io)?;
    Ok(Outcome {
        table,
        summary,
        log_path: runs[0].log_path.clone(),
    })
}

/// Writes `summary.json` and `table.md` into `dir`, each under a temporary name renamed
/// when complete.
fn write_outputs(dir: &Path, o: &Outcome) -> Result<(), ExperimentError> {
    std::fs::create_dir_all(dir).map_err(ExperimentError::io)?;
    // Compact: the signals make a pretty-printed summary several megabytes.
    let summary = serde_json::to_string(&o.summary).map_err(ExperimentError::io)?;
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
    let io = |file: &str, e: std::io::Error| {
        ExperimentError::io(format!("{}: {e}", dir.join(file).display()))
    };
    crate::atomic::write(&dir.join("summary.json"), summary.as_bytes())
        .map_err(|e| io("summary.json", e))?;
    if let Err(e) = crate::atomic::write(&dir.join("table.md"), md.as_bytes()) {
        let _ = std::fs::remove_file(dir.join("summary.json"));
        return Err(io("table.md", e));
    }
    Ok(())
}
