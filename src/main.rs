//! `invdyn`: the command-line front end of the invdyn workspace.
//!
//! ```text
//! invdyn robots
//! invdyn dynamics --robot puma560 --input states.csv --quantity tau [--output tau.csv]
//! invdyn dynamics --robot arm.urdf --tip tool0 --input states.csv --quantity fk
//! ```
//!
//! Every failure is reported on stderr as `error: ...` with a non-zero exit status
//! (1 for a failed command, 2 for a command line clap rejects); nothing here panics on
//! user input. See [`cli`] for the subcommands.

mod cli;

use std::process::ExitCode;

fn main() -> ExitCode {
    cli::main()
}
