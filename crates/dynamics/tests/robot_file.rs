//! Robot files: shipped robots by name and by path, the TOML/JSON format, and clear
//! errors for malformed files.

mod common;

use invdyn_dynamics::robot_file::{RobotFile, load, load_path, load_urdf, shipped_names};
use invdyn_dynamics::*;

const PUMA: &str = include_str!("../models/puma560.toml");

#[test]
fn shipped_robots_load_by_name_and_path() {
    assert_eq!(shipped_names(), vec!["puma560", "crs_a460"]);
    let by_name = Model::load("puma560").unwrap();
    assert_eq!(by_name.dof(), 6);
    assert_eq!(by_name.name(), "puma560");
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("models");
    let by_path = load_path(&dir.join("puma560.toml")).unwrap();
    assert_eq!(by_name, by_path);
    let urdf = load(dir.join("puma560.urdf").to_str().unwrap()).unwrap();
    assert_eq!(urdf.dof(), 6);
    let crs = Model::load("crs_a460").unwrap();
    assert!(crs.has_motors());
    assert!(!by_name.has_motors());
    assert_eq!(crs.joints()[0].motor.unwrap().encoder_lines, 1000);
    assert!(crs.pose("ready").is_some());
}

#[test]
fn the_shipped_urdf_loads_by_name() {
    // No file `puma560.urdf` in the test's working directory (the crate root).
    assert!(!std::path::Path::new("puma560.urdf").exists());
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("models");
    let from_file = load(dir.join("puma560.urdf").to_str().unwrap()).unwrap();
    assert_eq!(load("puma560.urdf").unwrap(), from_file);
    assert_eq!(load_urdf("puma560.urdf", None).unwrap(), from_file);
    // The TOML model has the same rigid bodies.
    let toml = Model::load("puma560").unwrap().without_friction();
    let (q, qd, qdd) = ([0.3, -0.7, 1.1, 0.4, -0.2, 0.9], [0.5; 6], [-1.0; 6]);
    let (mut a, mut b) = ([0.0; 6], [0.0; 6]);
    rne(&toml, &mut Workspace::new(&toml), &q, &qd, &qdd, &mut a).unwrap();
    rne(
        &from_file,
        &mut Workspace::new(&from_file),
        &q,
        &qd,
        &qdd,
        &mut b,
    )
    .unwrap();
    for i in 0..6 {
        assert!(
            (a[i] - b[i]).abs() < 1e-9 * (1.0 + a[i].abs()),
            "{a:?} vs {b:?}"
        );
    }
}

#[test]
fn a_missing_path_is_file_not_found_not_an_unknown_robot() {
    for path in ["no_such_arm.urdf", "models/none.toml", "/nonexistent/robot"] {
        let e = load(path).unwrap_err();
        assert_eq!(
            e,
            DynamicsError::FileNotFound {
                path: path.to_string()
            }
        );
        let msg = e.to_string();
        assert!(
            msg.contains(path) && !msg.contains("unknown robot"),
            "{msg}"
        );
    }
    let e = load_urdf("no_such_arm.urdf", Some("tool0")).unwrap_err();
    assert!(matches!(e, DynamicsError::FileNotFound { .. }), "{e}");
    // A bare name is a robot name: the shipped names are listed.
    let e = load("no_such_robot").unwrap_err();
    assert!(matches!(e, DynamicsError::UnknownRobot { .. }), "{e}");
    assert!(e.to_string().contains("puma560.urdf"), "{e}");
}

#[test]
fn shipped_parameters_equal_the_shared_data() {
    // The shipped TOML reproduces every number of tests/data/*.json.
    for (name, file) in [("puma560", "puma560.json"), ("crs_a460", "crs_a460.json")] {
        let json = common::read_json(file);
        let model = Model::load(name).unwrap();
        let file = RobotFile::from_toml_str(
            robot_file::SHIPPED
                .iter()
                .find(|(n, _)| *n == name)
                .unwrap()
                .1,
            name,
        )
        .unwrap();
        for (i, (l, j)) in file
            .links
            .iter()
            .zip(json["links"].as_array().unwrap())
            .enumerate()
        {
            let f = |k: &str| j[k].as_f64().unwrap();
            assert_eq!(
                (l.a, l.alpha, l.d, l.offset, l.mass),
                (f("a"), f("alpha"), f("d"), f("offset"), f("m")),
                "{name} link {i}"
            );
            assert_eq!(l.com.to_vec(), common::vecf(&j["r"]));
            let d = l.drive.unwrap();
            assert_eq!(
                (d.gear_ratio, d.motor_inertia, d.viscous),
                (f("G"), f("Jm"), f("B"))
            );
            assert_eq!(d.coulomb.to_vec(), common::vecf(&j["Tc"]));
            assert_eq!(l.limits.unwrap().to_vec(), common::vecf(&j["qlim"]));
            assert_eq!(model.joints()[i].drive, d);
        }
    }
}

#[test]
fn toml_round_trip() {
    let file = RobotFile::from_toml_str(PUMA, "puma").unwrap();
    let text = file.to_toml_string();
    let back = RobotFile::from_toml_str(&text, "round trip").unwrap();
    assert_eq!(file, back);
    let json = serde_json::to_string(&file).unwrap();
    assert_eq!(RobotFile::from_json_str(&json, "json").unwrap(), file);
    // A whole model (chain form) survives serde too.
    let model = file.build().unwrap();
    let s = serde_json::to_string(&model).unwrap();
    let m2: Model = serde_json::from_str(&s).unwrap();
    assert_eq!(model, m2);
}

fn err_of(text: &str) -> String {
    match RobotFile::from_toml_str(text, "test.toml").and_then(|f| f.build()) {
        Ok(_) => panic!("expected an error"),
        Err(e) => e.to_string(),
    }
}

#[test]
fn malformed_files_name_the_field() {
    let cases: Vec<(String, &str)> = vec![
        (
            PUMA.replacen("mass = 17.4", "mass = -17.4", 1),
            "joint[1] (j2).inertial.mass",
        ),
        (PUMA.replacen("mass = 17.4", "mass = \"heavy\"", 1), "mass"),
        (PUMA.replacen("mass = 17.4", "masss = 17.4", 1), "masss"),
        (
            PUMA.replacen(
                "inertia = [[0.13, 0.0, 0.0], [0.0, 0.524, 0.0], [0.0, 0.0, 0.539]]",
                "inertia = [[0.13, 0.0, 0.0], [0.0, -0.524, 0.0], [0.0, 0.0, 0.539]]",
                1,
            ),
            "positive semi-definite",
        ),
        (
            PUMA.replacen(
                "inertia = [[0.13, 0.0, 0.0]",
                "inertia = [[0.13, 0.2, 0.0]",
                1,
            ),
            "symmetric",
        ),
        (PUMA.replacen("format = 1", "format = 7", 1), "format"),
        (
            PUMA.replacen(
                "convention = \"standard_dh\"",
                "convention = \"modified_dh\"",
                1,
            ),
            "convention",
        ),
        (
            PUMA.replacen("gear_ratio = -62.6111", "gear_ratio = 0.0", 1),
            "gear_ratio",
        ),
        (
            PUMA.replacen("coulomb = [0.395, -0.435]", "coulomb = [0.395, 0.435]", 1),
            "coulomb[1]",
        ),
        (
            PUMA.replacen("joint = \"revolute\"", "joint = \"spherical\"", 1),
            "spherical",
        ),
        (
            PUMA.replacen("qz = [0.0, 0.0, 0.0, 0.0, 0.0, 0.0]", "qz = [0.0, 0.0]", 1),
            "poses.qz",
        ),
        (
            PUMA.replacen(
                "limits = [-2.792526803190927, 2.792526803190927]",
                "limits = [2.8, -2.8]",
                1,
            ),
            "limits",
        ),
        (
            PUMA.replacen("gravity = [0.0, 0.0, -9.81]", "gravity = [0.0, -9.81]", 1),
            "gravity",
        ),
        ("this is = not [ toml".to_string(), "test.toml"),
    ];
    for (text, needle) in cases {
        assert_ne!(text, PUMA, "case `{needle}` did not modify the file");
        let e = err_of(&text);
        assert!(
            e.contains(needle),
            "error `{e}` does not mention `{needle}`"
        );
    }
    let e = Model::load("no_such_robot").unwrap_err().to_string();
    assert!(e.contains("puma560") && e.contains("no_such_robot"), "{e}");
    let e = load_path(std::path::Path::new("/nonexistent/robot.toml")).unwrap_err();
    assert!(matches!(e, DynamicsError::FileNotFound { .. }), "{e}");
    let e = load_path(std::path::Path::new("src/lib.rs"))
        .unwrap_err()
        .to_string();
    assert!(e.contains("extension"), "{e}");
}
