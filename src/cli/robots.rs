//! `invdyn robots`: the shipped robots and their degrees of freedom.

use std::io::Write;

use invdyn_dynamics::robot_file;

use super::error::CliError;

/// Prints one line per shipped robot: name and number of joints.
pub fn run() -> Result<(), CliError> {
    let names = robot_file::shipped_names();
    let width = names.iter().map(|n| n.len()).max().unwrap_or(0).max(4);
    let mut text = format!("{:<width$}  dof\n", "name");
    for name in names {
        let model = robot_file::load_shipped(name).map_err(|source| CliError::Robot {
            robot: name.to_string(),
            source,
        })?;
        text.push_str(&format!("{name:<width$}  {}\n", model.dof()));
    }
    std::io::stdout()
        .lock()
        .write_all(text.as_bytes())
        .map_err(|source| CliError::Write {
            path: "<stdout>".to_string(),
            source,
        })
}
