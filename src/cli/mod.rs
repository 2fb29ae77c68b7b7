//! The `invdyn` command line: argument definitions, subcommands and their helpers.
//!
//! One concept per module:
//! * [`args`] — the clap definitions of the command line;
//! * [`error`] — [`CliError`], every way a command can fail;
//! * [`robot`] — loading `--robot` (shipped name, robot file or URDF with `--tip`);
//! * [`quantity`] — what `--quantity` computes: its input columns, output columns and
//!   evaluation per state;
//! * [`states`] — reading and validating the input CSV;
//! * [`output`] — writing the result CSV;
//! * [`dynamics`] — the `dynamics` subcommand;
//! * [`robots`] — the `robots` subcommand;
//! * [`run`] — the `list` and `run` subcommands (experiments);
//! * [`fit`] — the `fit` subcommand (the work is in the library's `invdyn::fit`);
//! * [`sweep`] — the `sweep` subcommand (the work is in `invdyn::experiments::sweep`).

pub mod args;
pub mod dynamics;
pub mod error;
pub mod fit;
pub mod output;
pub mod quantity;
pub mod robot;
pub mod robots;
pub mod run;
pub mod states;
pub mod sweep;

use std::io::Write;
use std::process::ExitCode;

use clap::Parser;

use args::{Cli, Command};
pub use error::CliError;

/// Parses the command line, runs the subcommand and turns its outcome into an exit code.
///
/// Usage errors are printed by clap (exit status 2); command failures as `error: ...`
/// on stderr (exit status 1).
pub fn main() -> ExitCode {
    let cli = Cli::parse();
    match run(cli.command) {
        Ok(()) => ExitCode::SUCCESS,
        // A closed stdout (e.g. `invdyn ... | head`) is not a failure of the command.
        Err(CliError::Write { ref source, .. })
            if source.kind() == std::io::ErrorKind::BrokenPipe =>
        {
            ExitCode::SUCCESS
        }
        Err(e) => {
            let _ = writeln!(std::io::stderr(), "error: {e}");
            ExitCode::FAILURE
        }
    }
}

/// Runs one subcommand.
pub fn run(command: Command) -> Result<(), CliError> {
    match command {
        Command::Dynamics(args) => dynamics::run(&args),
        Command::Robots => robots::run(),
        Command::Fit(args) => fit::run(&args),
        Command::List => run::list(),
        Command::Run(args) => run::run(&args),
        Command::Sweep(args) => sweep::run(&args),
    }
}
