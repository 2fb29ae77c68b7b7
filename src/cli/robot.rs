//! Loading the robot named by `--robot` (and `--tip`).

use std::path::Path;

use invdyn_dynamics::{DynamicsError, Model, robot_file};

use super::error::CliError;

/// True when `robot` names a URDF (by extension, `.urdf` or `.xml`: a file, or a
/// shipped URDF such as `puma560.urdf`) rather than a shipped robot or a
/// `.toml`/`.json` robot file.
pub fn is_urdf(robot: &str) -> bool {
    if robot_file::shipped_names().contains(&robot) {
        return false;
    }
    Path::new(robot)
        .extension()
        .and_then(|e| e.to_str())
        .is_some_and(|e| e.eq_ignore_ascii_case("urdf") || e.eq_ignore_ascii_case("xml"))
}

/// Loads a shipped robot by name, or a robot file or URDF by path. `tip` names the
/// end-effector link of a URDF and is an error for any other robot.
pub fn load(robot: &str, tip: Option<&str>) -> Result<Model, CliError> {
    let urdf = is_urdf(robot);
    if tip.is_some() && !urdf {
        return Err(CliError::TipNotUrdf {
            robot: robot.to_string(),
        });
    }
    let loaded = if urdf {
        robot_file::load_urdf(robot, tip)
    } else {
        Model::load(robot)
    };
    loaded.map_err(|e| match e {
        DynamicsError::UnknownRobot { .. } => CliError::UnknownRobot(e),
        source => CliError::Robot {
            robot: robot.to_string(),
            source,
        },
    })
}
