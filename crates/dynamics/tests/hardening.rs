//! Issue 14: robot descriptions must be physical (documented bounds in
//! `invdyn_dynamics::limits`), model edits validate the same way, and no checked
//! computation returns a non-finite number silently.

use invdyn_dynamics::limits::{MAX_IK_ITERATIONS, MAX_ROBOT_FILE_BYTES};
use invdyn_dynamics::regressor::{link_parameters_valid, n_parameters, parameters};
use invdyn_dynamics::robot_file::{RobotFile, load_path};
use invdyn_dynamics::urdf::from_urdf_str;
use invdyn_dynamics::*;
use nalgebra::{DMatrix, Isometry3, Matrix3, Rotation3, Translation3, UnitQuaternion, Vector3};
use proptest::prelude::*;

const PUMA: &str = include_str!("../models/puma560.toml");
const CRS: &str = include_str!("../models/crs_a460.toml");

fn toml_err(text: &str) -> String {
    assert_ne!(text, PUMA, "the edit did not change the file");
    match RobotFile::from_toml_str(text, "edited.toml").and_then(|f| f.build()) {
        Ok(_) => panic!("the edited file was accepted"),
        Err(e) => e.to_string(),
    }
}

fn assert_mentions(e: &str, needles: &[&str]) {
    for n in needles {
        assert!(e.contains(n), "error `{e}` does not mention `{n}`");
    }
}

#[test]
fn link_mass_of_1e308_is_refused_naming_link_value_and_bound() {
    // The reproducer of issue 14: such a file gave all-NaN torques.
    let e = toml_err(&PUMA.replacen("mass = 17.4", "mass = 1e308", 1));
    assert_mentions(
        &e,
        &["joint[1] (j2).inertial.mass", "1e308", "MAX_LINK_MASS"],
    );
    // The same in JSON.
    let file = RobotFile::from_toml_str(PUMA, "puma").unwrap();
    let mut json: serde_json::Value = serde_json::to_value(&file).unwrap();
    json["links"][1]["mass"] = serde_json::json!(1e308);
    let e = RobotFile::from_json_str(&json.to_string(), "puma.json")
        .unwrap()
        .build()
        .unwrap_err()
        .to_string();
    assert_mentions(&e, &["joint[1] (j2).inertial.mass", "1e308"]);
    // The bound itself is allowed, just above it is not.
    let at = PUMA.replacen("mass = 17.4", &format!("mass = {MAX_LINK_MASS:?}"), 1);
    RobotFile::from_toml_str(&at, "at")
        .unwrap()
        .build()
        .unwrap();
    toml_err(&PUMA.replacen("mass = 17.4", "mass = 10000.5", 1));
}

#[test]
fn inertia_must_satisfy_the_triangle_inequality_unless_massless() {
    let box_ = "inertia = [[0.13, 0.0, 0.0], [0.0, 0.524, 0.0], [0.0, 0.0, 0.539]]";
    let rod = "inertia = [[0.1, 0.0, 0.0], [0.0, 0.1, 0.0], [0.0, 0.0, 1.0]]";
    let e = toml_err(&PUMA.replacen(box_, rod, 1));
    assert_mentions(
        &e,
        &[
            "joint[1] (j2).inertial.inertia",
            "triangle inequality",
            "0.1 + 0.1 < 1",
        ],
    );
    // The same tensor on a massless link is accepted (documented rule: the PUMA 560's
    // link 1 is massless with I = diag(0, 0.35, 0)).
    let massless = PUMA
        .replacen(box_, rod, 1)
        .replacen("mass = 17.4", "mass = 0.0", 1)
        .replacen("com = [-0.3638, 0.006, 0.2275]", "com = [0.0, 0.0, 0.0]", 1);
    RobotFile::from_toml_str(&massless, "m")
        .unwrap()
        .build()
        .unwrap();
    // The tolerance is tight: the PUMA's link 3 (short by 4.6 % of its trace) loads, but
    // raising its Iyy from 0.086 to 0.09 (short by 6.9 %) is refused.
    let l3 = "inertia = [[0.066, 0.0, 0.0], [0.0, 0.086, 0.0], [0.0, 0.0, 0.0125]]";
    assert!(PUMA.contains(l3));
    let e = toml_err(&PUMA.replacen(l3, &l3.replace("0.086", "0.09"), 1));
    assert_mentions(&e, &["joint[2] (j3).inertial.inertia", "triangle"]);
    // Rotating a valid body does not make it invalid, and the URDF of the PUMA (massless
    // link 1 with inertia) still loads.
    let body = Inertial {
        mass: 2.0,
        com: Vector3::new(0.1, 0.0, 0.0),
        inertia: Matrix3::from_diagonal(&Vector3::new(0.02, 0.03, 0.05)),
    };
    let rotated = body.transformed(&Isometry3::rotation(Vector3::new(0.3, -1.1, 0.7)));
    rotated.validate("rotated").unwrap();
    assert!(rotated.inertia[(0, 1)].abs() > 1e-6);
    let urdf = std::fs::read_to_string(
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/puma560_from_dh.urdf"),
    )
    .unwrap();
    let m = from_urdf_str(&urdf, None).unwrap();
    assert_eq!(m.joints()[0].inertial.mass, 0.0);
}

#[test]
fn unphysical_numbers_in_robot_files_are_refused() {
    let box_ = "inertia = [[0.13, 0.0, 0.0], [0.0, 0.524, 0.0], [0.0, 0.0, 0.539]]";
    let cases: Vec<(String, Vec<&str>)> =
        vec![
        (
            PUMA.replacen(box_, &box_.replace("0.539", "2e6").replace("0.524", "2e6"), 1),
            vec!["joint[1] (j2).inertial.inertia", "MAX_LINK_INERTIA"],
        ),
        (
            PUMA.replacen("com = [-0.3638, 0.006, 0.2275]", "com = [-0.3638, 5e3, 0.2275]", 1),
            vec!["joint[1] (j2).inertial.com[1]", "5000", "MAX_LENGTH"],
        ),
        (
            PUMA.replacen("a = 0.4318", "a = 4318.0", 1),
            vec!["links[1] (j2).a", "MAX_LENGTH"],
        ),
        (
            PUMA.replacen("gear_ratio = 107.815", "gear_ratio = 1e-9", 1),
            vec!["joint[1] (j2).drive.gear_ratio", "1e-9", "MAX_GEAR_RATIO"],
        ),
        (
            PUMA.replacen("gear_ratio = 107.815", "gear_ratio = 1e9", 1),
            vec!["joint[1] (j2).drive.gear_ratio", "1e9"],
        ),
        (
            PUMA.replacen("motor_inertia = 0.0002", "motor_inertia = 1e300", 1),
            vec!["joint[0] (j1).drive.motor_inertia", "MAX_LINK_INERTIA"],
        ),
        (
            PUMA.replacen("viscous = 0.00148", "viscous = 1e300", 1),
            vec!["joint[0] (j1).drive.viscous", "MAX_JOINT_VISCOUS"],
        ),
        (
            PUMA.replacen("coulomb = [0.395, -0.435]", "coulomb = [1e300, -0.435]", 1),
            vec!["joint[0] (j1).drive.coulomb[0]", "MAX_JOINT_TORQUE"],
        ),
        (
            PUMA.replacen("coulomb = [0.395, -0.435]", "coulomb = [0.395, -1e300]", 1),
            vec!["joint[0] (j1).drive.coulomb[1]", "MAX_JOINT_TORQUE"],
        ),
        (
            PUMA.replacen("gravity = [0.0, 0.0, -9.81]", "gravity = [0.0, 0.0, -1e300]", 1),
            vec!["gravity[2]", "1e300", "MAX_GRAVITY"],
        ),
        (
            PUMA.replacen(
                "gravity = [0.0, 0.0, -9.81]",
                "gravity = [0.0, 0.0, -9.81]\nbase = [[1,0,0,1e9],[0,1,0,0],[0,0,1,0],[0,0,0,1]]",
                1,
            ),
            vec!["base[0][3]", "MAX_LENGTH"],
        ),
    ];
    for (text, needles) in cases {
        let e = toml_err(&text);
        assert_mentions(&e, &needles);
    }
    let crs_err = |from: &str, to: &str| {
        assert!(CRS.contains(from), "{from}");
        let text = CRS.replacen(from, to, 1);
        RobotFile::from_toml_str(&text, "crs")
            .and_then(|f| f.build())
            .unwrap_err()
            .to_string()
    };
    let r_a = CRS
        .lines()
        .find(|l| l.starts_with("r_a"))
        .unwrap()
        .to_string();
    assert_mentions(
        &crs_err(&r_a, "r_a = 1e-12"),
        &[
            "joint[0] (j1).motor.r_a",
            "1e-12",
            "MIN/MAX_MOTOR_RESISTANCE",
        ],
    );
    let k_m = CRS
        .lines()
        .find(|l| l.starts_with("k_m"))
        .unwrap()
        .to_string();
    assert_mentions(
        &crs_err(&k_m, "k_m = 1e9"),
        &["motor.k_m", "MAX_MOTOR_CONSTANT"],
    );
    let v_max = CRS
        .lines()
        .find(|l| l.starts_with("v_max"))
        .unwrap()
        .to_string();
    assert_mentions(
        &crs_err(&v_max, "v_max = 1e9"),
        &["motor.v_max", "MAX_MOTOR_VOLTAGE"],
    );
}

/// The PUMA's TOML with its link tables repeated to `n` links (and no poses).
fn puma_with_links(n: usize) -> String {
    let start = PUMA.find("[[links]]").unwrap();
    let head = &PUMA[..start];
    let head = &head[..head.find("[poses]").unwrap()];
    let links = &PUMA[start..];
    let mut text = head.to_string();
    for k in 0..n {
        let one = &links[..links[9..].find("[[links]]").map_or(links.len(), |e| e + 9)];
        text.push_str(&one.replacen("name = \"j1\"", &format!("name = \"k{k}\""), 1));
    }
    text
}

#[test]
fn joint_counts_are_checked_against_max_dof() {
    let ok = RobotFile::from_toml_str(&puma_with_links(MAX_DOF), "64")
        .unwrap()
        .build()
        .unwrap();
    assert_eq!(ok.dof(), MAX_DOF);
    let e = RobotFile::from_toml_str(&puma_with_links(MAX_DOF + 1), "65")
        .unwrap()
        .build()
        .unwrap_err()
        .to_string();
    assert_mentions(&e, &["links", "65", "MAX_DOF"]);
    // A chain-form spec (e.g. a serialised model) too.
    let mut spec = ok.into_spec();
    let extra = spec.joints[0].clone();
    spec.joints.push(JointSpec {
        name: "one_more".into(),
        ..extra
    });
    let e = Model::from_spec(spec).unwrap_err().to_string();
    assert_mentions(&e, &["joints", "65", "MAX_DOF"]);
}

fn urdf_chain(moving: usize, fixed: usize) -> String {
    let mut s = String::from("<robot name='long'><link name='l0'/>");
    for i in 0..moving + fixed {
        let kind = if i < moving { "revolute" } else { "fixed" };
        s.push_str(&format!(
            "<joint name='j{i}' type='{kind}'><parent link='l{i}'/><child link='l{}'/>\
             <origin xyz='0 0 0.1' rpy='0 0 0'/><axis xyz='0 1 0'/>\
             <limit lower='-1' upper='1' effort='10' velocity='1'/></joint>\
             <link name='l{}'><inertial><mass value='1'/>\
             <inertia ixx='0.01' ixy='0' ixz='0' iyy='0.01' iyz='0' izz='0.01'/></inertial></link>",
            i + 1,
            i + 1
        ));
    }
    s.push_str("</robot>");
    s
}

#[test]
fn urdf_link_and_joint_counts_are_bounded() {
    assert_eq!(from_urdf_str(&urdf_chain(3, 2), None).unwrap().dof(), 3);
    let e = from_urdf_str(&urdf_chain(MAX_DOF + 1, 0), None)
        .unwrap_err()
        .to_string();
    assert_mentions(&e, &["65 moving joints", "MAX_DOF"]);
    let e = from_urdf_str(&urdf_chain(2, MAX_URDF_LINKS), None)
        .unwrap_err()
        .to_string();
    assert_mentions(&e, &["1027 links", "MAX_URDF_LINKS"]);
}

#[test]
fn unphysical_urdfs_are_refused() {
    let base = urdf_chain(2, 0);
    let expect = |text: String, needles: &[&str]| {
        assert_ne!(text, base, "the edit did not change the URDF");
        let e = from_urdf_str(&text, None).unwrap_err().to_string();
        assert_mentions(&e, needles);
    };
    expect(
        base.replacen("<mass value='1'/>", "<mass value='1e308'/>", 1),
        &["link `l1`.inertial.mass", "1e308", "MAX_LINK_MASS"],
    );
    expect(
        base.replacen("izz='0.01'", "izz='0.5'", 1),
        &["link `l1`.inertial.inertia", "triangle"],
    );
    expect(
        base.replacen("lower='-1' upper='1'", "lower='NaN' upper='NaN'", 1),
        &["joint `j0`", "NaN"],
    );
    expect(
        base.replacen(
            "<axis xyz='0 1 0'/>",
            "<axis xyz='0 1 0'/><dynamics damping='1e300'/>",
            1,
        ),
        &["joint `j0`", "damping", "1e300"],
    );
    expect(
        base.replacen("<origin xyz='0 0 0.1'", "<origin xyz='0 0 1e9'", 1),
        &["joint `j0`", "MAX_LENGTH"],
    );
    expect(
        base.replacen("<axis xyz='0 1 0'/>", "<axis xyz='0 1e308 1e308'/>", 1),
        &["joint `j0`", "axis"],
    );
}

#[test]
fn oversized_robot_files_are_refused_before_reading() {
    let dir = std::env::temp_dir().join(format!("invdyn-hardening-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    for name in ["big.toml", "big.urdf"] {
        let path = dir.join(name);
        let f = std::fs::File::create(&path).unwrap();
        f.set_len(MAX_ROBOT_FILE_BYTES + 1).unwrap(); // sparse: nothing is written
        let e = load_path(&path).unwrap_err();
        assert!(matches!(e, DynamicsError::Io { .. }), "{e}");
        assert_mentions(&e.to_string(), &["MAX_ROBOT_FILE_BYTES", name]);
        std::fs::remove_file(&path).unwrap();
    }
    std::fs::remove_dir(&dir).unwrap();
}

#[test]
fn serialised_models_are_validated_on_load() {
    let model = Model::load("puma560").unwrap();
    let mut v = serde_json::to_value(&model).unwrap();
    // nalgebra writes a quaternion as [i, j, k, w].
    v["base"]["rotation"] = serde_json::json!([0.0, 0.0, 0.0, 3.0]);
    let e = serde_json::from_value::<Model>(v).unwrap_err().to_string();
    assert_mentions(&e, &["base.rotation", "unit quaternion"]);
    let mut v = serde_json::to_value(&model).unwrap();
    v["joints"][2]["inertial"]["mass"] = serde_json::json!(1e308);
    let e = serde_json::from_value::<Model>(v).unwrap_err().to_string();
    assert_mentions(&e, &["joint[2] (j3).inertial.mass", "MAX_LINK_MASS"]);
    let mut v = serde_json::to_value(&model).unwrap();
    v["joints"][0]["placement"]["translation"] = serde_json::json!([0.0, 2e6, 0.0]);
    let e = serde_json::from_value::<Model>(v).unwrap_err().to_string();
    assert_mentions(
        &e,
        &["joint[0] (j1).placement.translation[1]", "MAX_EXTENT"],
    );
}

#[test]
fn model_edits_validate_like_robot_files() {
    let puma = Model::load("puma560").unwrap();
    let e = puma
        .with_point_payload(1e308, Vector3::zeros())
        .unwrap_err()
        .to_string();
    assert_mentions(&e, &["payload.mass", "1e308", "MAX_LINK_MASS"]);
    assert!(
        puma.with_point_payload(f64::NAN, Vector3::zeros())
            .unwrap_err()
            .to_string()
            .contains("payload.mass")
    );
    let e = puma
        .with_point_payload(2.0, Vector3::new(0.0, 0.0, 1e5))
        .unwrap_err()
        .to_string();
    assert_mentions(&e, &["payload.com[2]", "MAX_LENGTH"]);
    // Payload plus last link over the bound: the merged link is refused.
    let heavy = MAX_LINK_MASS - 0.05;
    puma.with_point_payload(heavy - 0.1, Vector3::zeros())
        .unwrap();
    let e = puma
        .with_point_payload(heavy, Vector3::zeros())
        .unwrap_err()
        .to_string();
    assert_mentions(
        &e,
        &["joint[5] (j6).inertial.mass", "with the payload attached"],
    );
    let e = puma.with_inertial_scale(1e6).unwrap_err().to_string();
    assert_mentions(&e, &["factor", "1e6", "inertial.mass"]);
    let e = puma
        .with_gravity(Vector3::new(0.0, 0.0, -1e300))
        .unwrap_err()
        .to_string();
    assert_mentions(&e, &["gravity[2]", "MAX_GRAVITY"]);
    let e = puma
        .with_tool_offset(Isometry3::translation(0.0, 0.0, 1e7))
        .unwrap_err()
        .to_string();
    assert_mentions(&e, &["tool.translation[2]", "MAX_EXTENT"]);
}

fn theta_of(model: &Model) -> Vec<f64> {
    let mut theta = vec![0.0; n_parameters(model)];
    parameters(model, &mut theta).unwrap();
    theta
}

#[test]
fn parameter_setters_validate_like_robot_files() {
    let puma = Model::load("puma560").unwrap();
    let n = puma.dof();
    let theta = theta_of(&puma);
    // A mass of 1e308 for link 1 (j2): theta[10].
    let mut huge = theta.clone();
    huge[10] = 1e308;
    let e = puma.with_parameters(&huge).unwrap_err().to_string();
    assert_mentions(&e, &["theta[10]", "MAX_LINK_MASS", "1e308"]);
    let mut est = puma.clone();
    assert!(!est.try_set_parameters(&huge));
    assert_eq!(est, puma);
    assert!(!link_parameters_valid(&huge[10..20]));
    assert!(link_parameters_valid(&theta[10..20]));
    // An inertia about the centre of mass that breaks the triangle inequality (Izz of
    // link 1 raised by 5 kg m^2, still positive definite).
    let mut rod = theta.clone();
    rod[19] += 5.0;
    let e = puma.with_parameters(&rod).unwrap_err().to_string();
    assert_mentions(&e, &["theta[10..20]", "triangle"]);
    // An adaptive estimate is not held to the triangle inequality (documented: the
    // adaptive law projects onto positive semi-definite inertias), but to every bound.
    assert!(link_parameters_valid(&rod[10..20]));
    let mut rod_est = puma.clone();
    assert!(rod_est.try_set_parameters(&rod));
    let mut far = theta.clone();
    far[11] = 2e6 * far[10]; // first moment m c with c = 2e6 m > MAX_EXTENT
    assert!(!link_parameters_valid(&far[10..20]));
    assert!(!est.try_set_parameters(&far));
    // Drive parameters above the joint-side bounds.
    let k = 10 * n + 4; // armature of joint 1
    let mut arm = theta.clone();
    arm[k] = 1e7;
    let e = puma.with_parameters(&arm).unwrap_err().to_string();
    assert_mentions(&e, &[&format!("theta[{k}]"), "MAX_LINK_INERTIA"]);
    assert!(!est.try_set_parameters(&arm));
    assert_eq!(est, puma);
    // Valid estimates still pass and the estimate's edits never panic.
    assert!(est.try_set_parameters(&theta));
    let _ = est.without_friction().without_armature().gravity_only();
}

#[test]
fn ik_iterations_are_bounded() {
    let opts = IkOptions {
        max_iterations: MAX_IK_ITERATIONS + 1,
        ..IkOptions::default()
    };
    let e = opts.validate().unwrap_err().to_string();
    assert_mentions(&e, &["options.max_iterations", "MAX_IK_ITERATIONS"]);
}

/// A revolute joint about a horizontal axis carrying two prismatic joints along the
/// same horizontal direction: huge prismatic values move the masses far out.
fn slider() -> Model {
    let body = Inertial {
        mass: 1.0,
        com: Vector3::zeros(),
        inertia: Matrix3::from_diagonal(&Vector3::new(0.01, 0.01, 0.01)),
    };
    let link = |name: &str, kind: JointKind, alpha: f64| DhLink {
        name: name.into(),
        kind,
        a: 0.0,
        alpha,
        d: 0.0,
        offset: 0.0,
        inertial: body,
        limits: None,
        velocity_limit: None,
        drive: Drive::default(),
        motor: None,
    };
    DhRobot {
        name: "slider".into(),
        gravity: Vector3::new(0.0, 0.0, -9.81),
        base: Isometry3::rotation(Vector3::x() * std::f64::consts::FRAC_PI_2),
        tool: Isometry3::identity(),
        links: vec![
            link("r", JointKind::Revolute, std::f64::consts::FRAC_PI_2),
            link("p1", JointKind::Prismatic, 0.0),
            link("p2", JointKind::Prismatic, 0.0),
        ],
        poses: Default::default(),
    }
    .build()
    .unwrap()
}

fn overflowed(r: Result<()>, quantity: &str) {
    match r {
        Err(DynamicsError::NonFiniteResult {
            quantity: q, value, ..
        }) => {
            assert_eq!(q, quantity);
            assert!(!value.is_finite());
        }
        other => panic!("expected a non-finite `{quantity}`, got {other:?}"),
    }
}

#[test]
fn overflowing_results_are_errors_naming_the_quantity() {
    let puma = Model::load("puma560").unwrap();
    let mut ws = Workspace::new(&puma);
    let q = puma.pose("qn").unwrap().to_vec();
    let fast = [1e200, 0.0, 0.0, 0.0, 0.0, 0.0]; // qd1 = 1e200: the issue's state row
    let mut qd = [0.1; 6];
    qd[1] = 1e200;
    let zero = [0.0; 6];
    let mut out = [0.0; 6];
    // RNE, inverse dynamics, Coriolis, forward dynamics with qd = 1e200.
    overflowed(rne(&puma, &mut ws, &q, &qd, &zero, &mut out), "tau");
    let e = rne(&puma, &mut ws, &q, &qd, &zero, &mut out)
        .unwrap_err()
        .to_string();
    assert_mentions(&e, &["tau[", "not finite", "overflowed"]);
    overflowed(
        inverse_dynamics(&puma, &mut ws, &q, &qd, &zero, &mut out),
        "tau",
    );
    overflowed(coriolis_torque(&puma, &mut ws, &q, &qd, &mut out), "c");
    overflowed(
        forward_dynamics(&puma, &mut ws, &q, &qd, &zero, &mut out),
        "qdd",
    );
    overflowed(
        forward_dynamics_full(&puma, &mut ws, &q, &fast, &zero, &mut out),
        "qdd",
    );
    let mut c = DMatrix::zeros(6, 6);
    overflowed(coriolis_matrix(&puma, &mut ws, &q, &qd, &mut c), "C");
    overflowed(
        kinetic_energy(&puma, &mut ws, &q, &qd).map(|_| ()),
        "kinetic_energy",
    );
    let mut y = DMatrix::zeros(6, 84);
    overflowed(
        regressor::regressor(&puma, &mut ws, &q, &qd, &zero, &mut y),
        "Y",
    );
    overflowed(friction_torque(&puma, &[1e308; 6], &mut out), "friction");
    let mut rhs = [1e308; 6];
    overflowed(solve_mass(&puma, &mut ws, &q, &mut rhs, true), "M^-1 rhs");
    // Voltages of the CRS A460.
    let crs = Model::load("crs_a460").unwrap();
    let mut wc = Workspace::new(&crs);
    let qc = [0.0; 6];
    overflowed(
        motor_voltages(&crs, &mut wc, &qc, &qd, &zero, &mut out),
        "v",
    );
    overflowed(
        forward_dynamics_voltage(&crs, &mut wc, &qc, &qd, &zero, &mut out),
        "qdd",
    );
    // Gravity, mass matrix, kinematics of prismatic joints moved 1e308 (or 1e200) out.
    let s = slider();
    let mut w3 = Workspace::new(&s);
    let far = [0.3, 1e308, 1e308];
    let mut g3 = [0.0; 3];
    overflowed(gravity_torque(&s, &mut w3, &far, &mut g3), "g");
    overflowed(
        potential_energy(&s, &mut w3, &far).map(|_| ()),
        "potential_energy",
    );
    let mut m3 = DMatrix::zeros(3, 3);
    overflowed(mass_matrix(&s, &mut w3, &[0.3, 1e200, 0.0], &mut m3), "M");
    overflowed(
        mass_matrix_full(&s, &mut w3, &[0.3, 1e200, 0.0], &mut m3),
        "M",
    );
    overflowed(
        forward_kinematics(&s, &mut w3, &far).map(|_| ()),
        "tool pose",
    );
    overflowed(
        kinematics::forward_kinematics_matrix(&s, &mut w3, &far).map(|_| ()),
        "tool position",
    );
    overflowed(link_pose(&s, &mut w3, &far, 2).map(|_| ()), "link pose");
    let mut j = DMatrix::zeros(6, 3);
    overflowed(jacobian(&s, &mut w3, &far, &mut j), "J");
    // Ordinary states are unaffected.
    rne(&puma, &mut ws, &q, &[0.1; 6], &[0.5; 6], &mut out).unwrap();
    gravity_torque(&s, &mut w3, &[0.3, 0.2, 0.1], &mut g3).unwrap();
    // Non-finite inputs are refused before anything is computed, naming the argument
    // and the index.
    let mut qd = [0.0; 6];
    qd[3] = f64::INFINITY;
    let e = inverse_dynamics(&puma, &mut ws, &[0.0; 6], &qd, &[0.0; 6], &mut out).unwrap_err();
    assert!(
        matches!(
            e,
            DynamicsError::NonFinite {
                name: "qd",
                index: 3,
                ..
            }
        ),
        "{e}"
    );
    let mut tau = [0.0; 6];
    tau[5] = f64::NAN;
    let e = forward_dynamics(&puma, &mut ws, &[0.0; 6], &[0.0; 6], &tau, &mut out).unwrap_err();
    assert!(
        matches!(
            e,
            DynamicsError::NonFinite {
                name: "tau",
                index: 5,
                ..
            }
        ),
        "{e}"
    );
}

/// A rigid body as a random mass distribution: a solid ellipsoid of semi-axes `axes`
/// (principal moments `m/5 (b^2 + c^2)`, ...), rotated by `rpy`, at `com`.
fn ellipsoid(mass: f64, axes: [f64; 3], rpy: [f64; 3], com: [f64; 3]) -> Inertial {
    let [a, b, c] = axes.map(|v| v * v);
    let d = Matrix3::from_diagonal(&Vector3::new(b + c, a + c, a + b)) * (mass / 5.0);
    let r = Rotation3::from_euler_angles(rpy[0], rpy[1], rpy[2]);
    Inertial {
        mass,
        com: Vector3::from(com),
        inertia: r.matrix() * d * r.matrix().transpose(),
    }
}

/// Random physical chains: 1 to 7 joints, revolute or prismatic, with masses up to
/// `max_mass`, lengths (DH `a`, `d`, centres of mass) up to `max_len` and bodies
/// (ellipsoid semi-axes) up to `max_axis`.
fn physical_chain(max_mass: f64, max_len: f64, max_axis: f64) -> impl Strategy<Value = Model> {
    let row = (
        any::<bool>(),
        prop::array::uniform3(-1.0..1.0f64),
        -3.2..3.2f64,
        (0.1..1.0f64, prop::array::uniform3(0.01..1.0f64)),
        (
            prop::array::uniform3(-3.2..3.2f64),
            prop::array::uniform3(-1.0..1.0f64),
        ),
        (10.0..200.0f64, 1e-5..1e-3f64, 0.0..1e-2f64, 0.0..0.5f64),
    );
    prop::collection::vec(row, 1..8).prop_map(move |rows| {
        let links = rows
            .into_iter()
            .enumerate()
            .map(
                |(i, (prismatic, [a, d, offset], alpha, (m, axes), (rpy, com), (g, jm, b, tc)))| {
                    DhLink {
                        name: format!("j{i}"),
                        kind: if prismatic {
                            JointKind::Prismatic
                        } else {
                            JointKind::Revolute
                        },
                        a: a * max_len,
                        alpha,
                        d: d * max_len,
                        offset,
                        inertial: ellipsoid(
                            m * max_mass,
                            axes.map(|v| v * max_axis),
                            rpy,
                            com.map(|v| v * max_len),
                        ),
                        limits: None,
                        velocity_limit: None,
                        drive: Drive {
                            gear_ratio: g,
                            motor_inertia: jm,
                            viscous: b,
                            coulomb: [tc, -tc],
                        },
                        motor: None,
                    }
                },
            )
            .collect();
        DhRobot {
            name: "random".into(),
            gravity: Vector3::new(0.2, -0.1, -9.81),
            base: Isometry3::from_parts(
                Translation3::new(0.1, 0.0, 0.2),
                UnitQuaternion::from_euler_angles(0.1, 0.2, 0.3),
            ),
            tool: Isometry3::translation(0.0, 0.0, 0.1),
            links,
            poses: Default::default(),
        }
        .build()
        .expect("a physical chain is accepted")
    })
}

fn state_of(n: usize, raw: &[f64], scale: f64) -> Vec<f64> {
    (0..n).map(|i| raw[i % raw.len()] * scale).collect()
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 64, ..ProptestConfig::default() })]

    /// Random physical models and bounded states: every checked quantity is finite (no
    /// error) and forward dynamics of the inverse dynamics' torque returns `qdd`.
    #[test]
    fn physical_models_give_finite_torques_and_fd_inverts_id(
        model in physical_chain(20.0, 1.0, 1.0),
        raw in prop::collection::vec(-1.0..1.0f64, 21),
    ) {
        let n = model.dof();
        let q = state_of(n, &raw[0..7], 3.0);
        let qd = state_of(n, &raw[7..14], 5.0);
        let qdd = state_of(n, &raw[14..21], 20.0);
        let mut ws = Workspace::new(&model);
        let mut tau = vec![0.0; n];
        inverse_dynamics(&model, &mut ws, &q, &qd, &qdd, &mut tau).unwrap();
        prop_assert!(tau.iter().all(|v| v.is_finite()));
        let mut back = vec![0.0; n];
        forward_dynamics_full(&model, &mut ws, &q, &qd, &tau, &mut back).unwrap();
        for i in 0..n {
            prop_assert!(
                (back[i] - qdd[i]).abs() <= 1e-6 * (1.0 + qdd[i].abs()),
                "qdd[{}] {} vs {}", i, back[i], qdd[i]
            );
        }
        let mut m = DMatrix::zeros(n, n);
        mass_matrix_full(&model, &mut ws, &q, &mut m).unwrap();
        let mut g = vec![0.0; n];
        gravity_torque(&model, &mut ws, &q, &mut g).unwrap();
        let mut j = DMatrix::zeros(6, n);
        jacobian(&model, &mut ws, &q, &mut j).unwrap();
    }

    /// Models at the documented bounds (links of up to `MAX_LINK_MASS`, lengths of up to
    /// `MAX_LENGTH`) with bounded states still give finite results: the bounds leave no
    /// room for overflow.
    #[test]
    fn models_at_the_bounds_stay_finite(
        // Ellipsoids of 1e4 kg with semi-axes up to 15 m: principal moments up to
        // 0.9e6 kg m^2, just inside MAX_LINK_INERTIA.
        model in physical_chain(MAX_LINK_MASS, 0.9 * MAX_LENGTH / 2.0, 15.0),
        raw in prop::collection::vec(-1.0..1.0f64, 21),
    ) {
        let n = model.dof();
        let q = state_of(n, &raw[0..7], 3.0);
        let qd = state_of(n, &raw[7..14], 10.0);
        let qdd = state_of(n, &raw[14..21], 100.0);
        let mut ws = Workspace::new(&model);
        let mut tau = vec![0.0; n];
        inverse_dynamics(&model, &mut ws, &q, &qd, &qdd, &mut tau).unwrap();
        let mut m = DMatrix::zeros(n, n);
        mass_matrix_full(&model, &mut ws, &q, &mut m).unwrap();
        let mut c = DMatrix::zeros(n, n);
        coriolis_matrix(&model, &mut ws, &q, &qd, &mut c).unwrap();
        forward_kinematics(&model, &mut ws, &q).unwrap();
        prop_assert!(tau.iter().all(|v| v.is_finite()));
    }

    /// A body with mass whose principal moments break the triangle inequality by more
    /// than the tolerance is refused in any orientation; the same tensor on a massless
    /// link, and a real mass distribution, are accepted.
    #[test]
    fn the_triangle_inequality_decides_validity(
        mass in 0.01..1e3f64,
        small in prop::array::uniform2(0.0..1.0f64),
        excess in 0.11..10.0f64,
        rpy in prop::array::uniform3(-3.2..3.2f64),
        axes in prop::array::uniform3(0.0..1.0f64),
    ) {
        let r = Rotation3::from_euler_angles(rpy[0], rpy[1], rpy[2]);
        let (a, b) = (small[0], small[1]);
        // c = (a + b)(1 + excess) + 0.01 > (1 + tol)/2 * trace for excess > 2 tol / (1 - tol).
        let c = (a + b) * (1.0 + excess) + 0.01;
        let d = Matrix3::from_diagonal(&Vector3::new(a, b, c));
        let bad = Inertial {
            mass,
            com: Vector3::zeros(),
            inertia: r.matrix() * d * r.matrix().transpose(),
        };
        let e = bad.validate("body").unwrap_err().to_string();
        prop_assert!(e.contains("triangle"), "{}", e);
        prop_assert!(!bad.is_physical());
        let massless = Inertial { mass: 0.0, ..bad };
        prop_assert!(massless.validate("body").is_ok());
        let good = ellipsoid(mass, axes, rpy, [0.1, -0.2, 0.3]);
        prop_assert!(good.validate("body").is_ok(), "{:?}", good);
    }
}
