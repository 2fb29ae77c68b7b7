//! `invdyn list` and `invdyn run`.

use std::io::Write;

use super::CliError;
use super::args::RunArgs;
use invdyn::experiments::{
    EXPERIMENTS, ExperimentError, RunOptions, definition_name, run as run_experiment,
};

fn out(text: &str) -> Result<(), CliError> {
    std::io::stdout()
        .write_all(text.as_bytes())
        .map_err(|source| CliError::Write {
            path: "<stdout>".into(),
            source,
        })
}

/// Lists the experiments, one a line: the name padded to the longest name, two spaces,
/// the description (so the descriptions start in one column).
pub fn list() -> Result<(), CliError> {
    use invdyn::experiments::sweep::SWEEPS;
    let width = EXPERIMENTS
        .iter()
        .map(|e| e.name.len())
        .chain(SWEEPS.iter().map(|s| s.name.len()))
        .max()
        .unwrap_or(0);
    let mut s = String::from("experiments (invdyn run NAME):\n");
    for e in EXPERIMENTS {
        s.push_str(&format!("  {:<width$}  {}\n", e.name, e.description));
    }
    s.push_str("sweeps (invdyn sweep NAME):\n");
    for e in SWEEPS {
        s.push_str(&format!("  {:<width$}  {}\n", e.name, e.description));
    }
    out(&s)
}

/// Runs one experiment and prints its table.
pub fn run(args: &RunArgs) -> Result<(), CliError> {
    // `invdyn run --config FILE`: the file names its experiment.
    let name = match (&args.name, &args.config) {
        (Some(n), _) => n.clone(),
        (None, Some(p)) => {
            let text = std::fs::read_to_string(p).map_err(|source| CliError::Read {
                path: p.display().to_string(),
                source,
            })?;
            definition_name(&text).map_err(|e| match e {
                ExperimentError::Config(m) => {
                    ExperimentError::Config(format!("{}: {m}", p.display()))
                }
                other => other,
            })?
        }
        (None, None) => {
            return Err(ExperimentError::Config(
                "name an experiment (`invdyn list`) or give `--config FILE`".into(),
            )
            .into());
        }
    };
    eprintln!(
        "running {name}{} ...",
        if args.quick { " (quick)" } else { "" }
    );
    let o = run_experiment(
        &name,
        &RunOptions {
            quick: args.quick,
            seed: args.seed,
            out: args.out.clone(),
            config: args.config.clone(),
            progress: true,
            seeds: args.seeds,
            on_progress: None,
        },
    )?;
    let mut s = o.table.to_text();
    if let Some(notes) = o.summary["notes"].as_array() {
        for n in notes {
            s.push_str(&format!("note: {}\n", n.as_str().unwrap_or_default()));
        }
    }
    let dis = o.table.disagreements();
    if !dis.is_empty() {
        s.push_str(&format!(
            "orderings of the thesis not reproduced: {}\n",
            dis.len()
        ));
        for d in dis.iter().take(10) {
            s.push_str(&format!("  {d}\n"));
        }
        if dis.len() > 10 {
            s.push_str(&format!(
                "  ... {} more in summary.json (`not_reproduced`)\n",
                dis.len() - 10
            ));
        }
    }
    if let Some(p) = &o.log_path {
        s.push_str(&format!("log: {}\n", p.display()));
    }
    s.push_str(&format!(
        "wall time {:.1} s\n",
        o.summary["timing"]["wall_s"].as_f64().unwrap_or(0.0)
    ));
    out(&s)
}
