//! `Model::with_link_errors`: per-joint parameter errors, checked against the uniform
//! edit (`with_parameter_error`), joint by joint, and on bad input.

use invdyn_dynamics::{LinkErrors, Model, ParameterError, rne};

fn puma() -> Model {
    Model::load("puma560").expect("shipped robot")
}

fn torque(m: &Model, q: &[f64], qd: &[f64], qdd: &[f64]) -> Vec<f64> {
    let mut ws = invdyn_dynamics::Workspace::new(m);
    let mut tau = vec![0.0; m.dof()];
    rne(m, &mut ws, q, qd, qdd, &mut tau).expect("rne");
    tau
}

#[test]
fn equal_errors_in_every_group_are_the_uniform_edit() {
    let m = puma();
    let n = m.dof();
    let e = 0.17;
    let all = LinkErrors {
        masses: vec![e; n],
        centres_of_mass: vec![e; n],
        inertias: vec![e; n],
        friction: vec![e; n],
        rotor_inertia: vec![e; n],
    };
    let a = m.with_link_errors(&all).unwrap();
    let b = m.with_parameter_error(e, ParameterError::ALL).unwrap();
    let q = [0.3, -0.7, 0.4, 1.1, -0.5, 0.9];
    let qd = [0.5, -0.2, 0.8, -1.0, 0.3, 0.6];
    let qdd = [1.0, 2.0, -1.5, 0.7, -0.3, 0.2];
    let (ta, tb) = (torque(&a, &q, &qd, &qdd), torque(&b, &q, &qd, &qdd));
    for (x, y) in ta.iter().zip(&tb) {
        assert!((x - y).abs() <= 1e-12 * (1.0 + y.abs()), "{ta:?} vs {tb:?}");
    }
    assert_ne!(ta, torque(&m, &q, &qd, &qdd));
}

#[test]
fn each_error_edits_its_own_joint_and_group_only() {
    let m = puma();
    let n = m.dof();
    let mut masses = vec![0.0; n];
    masses[2] = -0.2;
    let mut friction = vec![0.0; n];
    friction[4] = 0.5;
    let e = m
        .with_link_errors(&LinkErrors {
            masses,
            friction,
            ..LinkErrors::default()
        })
        .unwrap();
    for (i, (a, b)) in e.joints().iter().zip(m.joints()).enumerate() {
        let want_mass = if i == 2 {
            0.8 * b.inertial.mass
        } else {
            b.inertial.mass
        };
        assert!((a.inertial.mass - want_mass).abs() < 1e-12, "joint {i}");
        assert_eq!(a.inertial.com, b.inertial.com, "joint {i}");
        assert_eq!(a.inertial.inertia, b.inertial.inertia, "joint {i}");
        let f = if i == 4 { 1.5 } else { 1.0 };
        assert!(
            (a.drive.viscous - f * b.drive.viscous).abs() < 1e-12,
            "joint {i}"
        );
        assert_eq!(a.drive.motor_inertia, b.drive.motor_inertia, "joint {i}");
    }
    // No errors: the same model.
    let same = m.with_link_errors(&LinkErrors::default()).unwrap();
    assert_eq!(same.spec(), m.spec());
}

#[test]
fn bad_errors_are_refused_by_name() {
    let m = puma();
    let n = m.dof();
    let short = m.with_link_errors(&LinkErrors {
        inertias: vec![0.1; n - 1],
        ..LinkErrors::default()
    });
    let msg = short.unwrap_err().to_string();
    assert!(
        msg.contains("inertias") && msg.contains("6 joints"),
        "{msg}"
    );
    for bad in [-1.0, -3.0, f64::NAN, f64::INFINITY] {
        let mut v = vec![0.0; n];
        v[3] = bad;
        let r = m.with_link_errors(&LinkErrors {
            rotor_inertia: v,
            ..LinkErrors::default()
        });
        let msg = r.unwrap_err().to_string();
        assert!(msg.contains("rotor_inertia[3]"), "{msg}");
    }
    // A physical limit: a mass error that takes a link beyond MAX_LINK_MASS.
    let mut v = vec![0.0; n];
    v[1] = 1e9;
    let msg = m
        .with_link_errors(&LinkErrors {
            masses: v,
            ..LinkErrors::default()
        })
        .unwrap_err()
        .to_string();
    assert!(msg.contains("masses[1]"), "{msg}");
}
