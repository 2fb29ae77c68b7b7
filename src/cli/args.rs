//! Command-line definitions (clap derive).

use std::path::PathBuf;

use clap::{Args, Parser, Subcommand};

use super::quantity::{ModelChoice, Quantity};

/// Learning robot inverse dynamics: rigid-body dynamics of the shipped robots and of
/// URDF arms, evaluated on a CSV of joint states.
#[derive(Debug, Parser)]
#[command(name = "invdyn", version = invdyn::VERSION_LINE, about, long_about = None)]
pub struct Cli {
    /// The subcommand to run.
    #[command(subcommand)]
    pub command: Command,
}

/// The subcommands.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Evaluate a dynamics quantity (torques, M, G, FK, forward dynamics) for every row
    /// of a CSV of joint states.
    #[command(after_long_help = AFTER_DYNAMICS_HELP)]
    Dynamics(DynamicsArgs),
    /// List the robots shipped with invdyn (each name `--robot` accepts, the shipped URDF
    /// included) with their degrees of freedom and source.
    Robots,
    /// Train a learner on a CSV file and report its nMSE on another (per target: the mean
    /// squared error over the variance of the test column), with its timings and size.
    Fit(FitArgs),
    /// List the experiments `invdyn run` regenerates (the thesis' tables and figures)
    /// and the sweeps `invdyn sweep` runs, each with what it does.
    List,
    /// Run an experiment headless and print its table beside the thesis' numbers, its
    /// notes and the thesis' orderings it does not reproduce.
    Run(RunArgs),
    /// Run a Monte Carlo sweep (a shipped sweep, see `invdyn list`, or a sweep TOML
    /// file) on the local cores and print its summary per controller.
    Sweep(SweepArgs),
}

/// Arguments of `invdyn sweep`.
#[derive(Debug, Args)]
pub struct SweepArgs {
    /// A shipped sweep's name (see `invdyn list`) or a sweep definition file.
    pub sweep: String,
    /// Write rows.parquet, summary.md and summary.json (rows.csv with --csv,
    /// curves.parquet when the sweep asks for curves) into this folder, with the
    /// definition run (sweep.toml) and a journal of finished samples (journal.jsonl):
    /// running the same sweep with the same --quick setting into the same folder again
    /// resumes it (finished samples are not run again); a folder holding another sweep
    /// is refused unless --fresh. Without --out only the summary is printed.
    #[arg(long, value_name = "DIR")]
    pub out: Option<std::path::PathBuf>,
    /// Worker threads (0: every core; more than the cores is capped to them). Results do
    /// not depend on it.
    #[arg(long, value_name = "N", default_value_t = 0)]
    pub workers: usize,
    /// Run the sweep's `quick_samples` samples (its `samples` if it has none; a grid:
    /// its product once) with the base experiment's --quick durations (for tests and a
    /// first look).
    #[arg(long)]
    pub quick: bool,
    /// Also write rows.csv.
    #[arg(long)]
    pub csv: bool,
    /// Start over: discard the journal of an earlier run in --out (of this sweep or
    /// another) and run every sample.
    #[arg(long)]
    pub fresh: bool,
}

/// Arguments of `invdyn run`.
#[derive(Debug, Args)]
pub struct RunArgs {
    /// Experiment name (see `invdyn list`). With `--config FILE` it may be left out:
    /// the file's `name` says which experiment it defines (and must match a name given).
    #[arg(required_unless_present = "config")]
    pub name: Option<String>,
    /// Shorten the run: every duration divided by the definition's `quick_divisor` (for
    /// tests and a first look; the numbers then differ from the thesis').
    #[arg(long)]
    pub quick: bool,
    /// Seed of the random parts.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Write summary.json (table, settings, seed, tick statistics and the signals that
    /// invdyn.plot draws), table.md and, for the chapter 4, 5 and 6 tables, the MCAP log
    /// run.mcap into this folder (thesis-claims: each experiment's into DIR/<name>; with
    /// --seeds: the first seed's summary and log). Each file is written under a
    /// temporary name renamed when complete: a failing run leaves none.
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// Run this TOML definition (e.g. an edited copy of a shipped one) instead of the
    /// shipped definition of the experiment.
    #[arg(long, value_name = "FILE")]
    pub config: Option<PathBuf>,
    /// Repeat over K seeds (--seed, --seed + 1, ...; K from 1 to 100) in parallel, on at
    /// most as many threads as the machine has cores, and report every cell's mean +- sd.
    #[arg(long, value_name = "K", default_value_t = 1, value_parser = parse_seeds)]
    pub seeds: usize,
}

/// `--seeds K`: a whole number in `1..=MAX_SEEDS`.
fn parse_seeds(s: &str) -> Result<usize, String> {
    let max = invdyn::experiments::limits::MAX_SEEDS;
    match s.parse::<usize>() {
        Ok(k) if (1..=max).contains(&k) => Ok(k),
        _ => Err(format!(
            "`{s}` is not a number of seeds in 1..={max} (MAX_SEEDS)"
        )),
    }
}

/// Arguments of `invdyn fit`.
#[derive(Debug, Args)]
pub struct FitArgs {
    /// The learner.
    #[arg(long, value_enum)]
    pub model: invdyn::fit::ModelKind,
    /// Training CSV (header; target columns start with `y` unless --targets names them).
    #[arg(long, value_name = "FILE")]
    pub train: PathBuf,
    /// Test CSV holding the training file's input and target columns (found by name).
    #[arg(long, value_name = "FILE")]
    pub test: PathBuf,
    /// Comma-separated target columns (default: those whose names start with `y`).
    #[arg(long, value_delimiter = ',', value_name = "COLS")]
    pub targets: Option<Vec<String>>,
    /// Learner configuration (TOML; LWPR takes the reference library's parameter names;
    /// the linear model takes none).
    #[arg(long, value_name = "FILE")]
    pub config: Option<PathBuf>,
    /// Passes over the training rows for the online learners (the first in order, later
    /// ones reshuffled; the batch learners fit once); rows x epochs is at most
    /// 100,000,000 (MAX_UPDATES).
    #[arg(long, default_value_t = 1)]
    pub epochs: usize,
    /// Seed of the reshuffling of the later epochs.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Save the trained model (JSON), atomically; a model holding a NaN or an infinity is
    /// refused.
    #[arg(long, value_name = "FILE")]
    pub save: Option<PathBuf>,
    /// Print one JSON object instead of the table.
    #[arg(long)]
    pub json: bool,
}

/// Arguments of `invdyn dynamics`.
#[derive(Debug, Args)]
pub struct DynamicsArgs {
    /// Shipped robot name (see `invdyn robots`) or path to a .toml/.json robot file or a
    /// URDF file (.urdf or .xml).
    #[arg(long, value_name = "NAME|PATH")]
    pub robot: String,
    /// End-effector link of a URDF robot (default: the child of the last moving joint,
    /// when the moving joints form one chain). Only valid for URDF robots.
    #[arg(long, value_name = "LINK")]
    pub tip: Option<String>,
    /// Input CSV of joint states, one per row, with a header (`-` reads stdin).
    #[arg(long, value_name = "FILE")]
    pub input: PathBuf,
    /// The quantity to compute for every row.
    #[arg(long, value_enum)]
    pub quantity: Quantity,
    /// Which model: `full` (rigid body + motor armature + friction, as the Robotics
    /// Toolbox and the Python package's default `model="full"`) or `rigid` (the rigid
    /// body alone, as Pinocchio). Changes tau, mass and fd; gravity and fk are the same
    /// for both. [default: full]
    #[arg(long, value_enum, value_name = "MODEL")]
    pub model: Option<ModelChoice>,
    /// Output CSV (default: stdout). Written only once every row has been computed and
    /// found finite, under a temporary name renamed onto FILE when complete.
    #[arg(long, value_name = "FILE")]
    pub output: Option<PathBuf>,
}

const AFTER_DYNAMICS_HELP: &str = "\
Models (--model, the words of the Python package's `model=`):
  full (default)         rigid body + armature G^2 J_m + friction: tau = M qdd + C qd + G
                         + G^2 J_m qdd + friction(qd); mass = M + diag(G^2 J_m); fd is the
                         inverse of tau (the Robotics Toolbox's rne, inertia, accel)
  rigid                  the rigid body alone: tau = M qdd + C qd + G, mass = M, fd its
                         inverse (Pinocchio's rnea, crba, aba)
  tau-full and fd-full are deprecated spellings of tau and fd with --model full.

Input columns (n = the robot's degrees of freedom; the header must name them in order):
  tau                    q1..qn,qd1..qdn,qdd1..qddn
  fd                     q1..qn,qd1..qdn,tau1..taun
  gravity, mass, fk      q1..qn  (qd1..qdn and qdd1..qddn may follow; they are ignored)

Output columns:
  tau                    tau1..taun
  gravity                g1..gn
  mass                   m11,m12,...,mnn (row-major; m1_1,...,mn_n when n >= 10)
  fk                     x,y,z,r11,r12,r13,r21,r22,r23,r31,r32,r33 (tool frame in the world)
  fd                     qdd1..qddn

Units: SI and radians. Numbers are written with the shortest representation that reads
back to the same double.

Example:
  invdyn dynamics --robot puma560 --input states.csv --quantity tau --output tau.csv
  invdyn dynamics --robot puma560 --input states.csv --quantity tau --model rigid";
