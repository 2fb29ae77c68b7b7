//! `invdyn fit`: train a learner on one CSV, report its nMSE on another.

use std::io::Write;

use super::CliError;
use super::args::FitArgs;
use invdyn::fit::{FitRequest, fit};

/// Runs the fit and prints the report (a table, or one JSON object with `--json`).
pub fn run(args: &FitArgs) -> Result<(), CliError> {
    let report = fit(&FitRequest {
        model: args.model,
        train: args.train.clone(),
        test: args.test.clone(),
        targets: args.targets.clone(),
        config: args.config.clone(),
        epochs: args.epochs,
        seed: args.seed,
        save: args.save.clone(),
    })?;
    // warnings (e.g. a full LWPR pool) go to stderr in both output forms
    for w in &report.warnings {
        eprintln!("warning: {w}");
    }
    let text = if args.json {
        // A report is plain data: serialising it cannot fail.
        serde_json::to_string(&report).unwrap_or_default() + "\n"
    } else {
        report.to_text()
    };
    std::io::stdout()
        .write_all(text.as_bytes())
        .map_err(|source| CliError::Write {
            path: "<stdout>".into(),
            source,
        })
}
