//! `invdyn robots`: the robots shipped with invdyn, by every name `--robot` (and the
//! Python package's `Robot.load`) accepts, with their degrees of freedom.

use std::io::Write;

use invdyn_dynamics::robot_file;

use super::error::CliError;

/// Prints one line per shipped robot and per shipped URDF: the name to pass, the number
/// of joints and what it is, in columns aligned after the longest name (as `invdyn list`).
pub fn run() -> Result<(), CliError> {
    let failed = |name: &str| {
        let robot = name.to_string();
        move |source| CliError::Robot { robot, source }
    };
    let mut rows: Vec<(&str, usize, &str)> = Vec::new();
    for name in robot_file::shipped_names() {
        let model = robot_file::load_shipped(name).map_err(failed(name))?;
        rows.push((name, model.dof(), "robot file (TOML)"));
    }
    for (name, _) in robot_file::SHIPPED_URDF {
        let model = robot_file::load_urdf(name, None).map_err(failed(name))?;
        rows.push((
            name,
            model.dof(),
            "URDF (unless a file of that name exists)",
        ));
    }
    let width = rows.iter().map(|r| r.0.len()).max().unwrap_or(0).max(4);
    let mut text = format!("{:<width$}  dof  source\n", "name");
    for (name, dof, source) in rows {
        text.push_str(&format!("{name:<width$}  {dof:>3}  {source}\n"));
    }
    std::io::stdout()
        .lock()
        .write_all(text.as_bytes())
        .map_err(|source| CliError::Write {
            path: "<stdout>".to_string(),
            source,
        })
}
