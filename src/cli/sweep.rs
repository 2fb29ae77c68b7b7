//! `invdyn sweep`: a Monte Carlo sweep on the local cores.

use std::io::Write;

use super::CliError;
use super::args::SweepArgs;
use invdyn::experiments::sweep::SweepPlan;
use invdyn::experiments::sweep::run::{SweepOptions, definition, run as run_sweep};

/// Checks the sweep whole, runs it (resuming from `--out`'s journal) and prints its
/// summary.
pub fn run(args: &SweepArgs) -> Result<(), CliError> {
    let (text, dir) = definition(&args.sweep)?;
    let plan = SweepPlan::prepare(&text, dir.as_deref(), args.quick)?;
    eprintln!(
        "sweep {}{}: {} samples x {} controllers ...",
        plan.sweep.file.name,
        if args.quick { " (quick)" } else { "" },
        plan.samples.len(),
        plan.sweep.file.controllers.len()
    );
    let o = run_sweep(
        &plan,
        &SweepOptions {
            quick: args.quick,
            workers: args.workers,
            out: args.out.clone(),
            csv: args.csv,
            fresh: args.fresh,
            progress: true,
            on_progress: None,
        },
    )?;
    let mut s = o.markdown.clone();
    s.push_str(&format!(
        "\n{} samples run now, {} from the journal; {} of {} rows failed\n",
        o.ran,
        plan.samples.len() - o.ran,
        o.failed,
        o.rows.len()
    ));
    if let Some(d) = &args.out {
        s.push_str(&format!("results: {}\n", d.join("rows.parquet").display()));
    }
    std::io::stdout()
        .write_all(s.as_bytes())
        .map_err(|source| CliError::Write {
            path: "<stdout>".into(),
            source,
        })
}
