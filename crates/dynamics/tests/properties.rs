//! Cross-checks between algorithms and known properties of the equations of motion,
//! on the shipped robots and on random chains (proptest).

use invdyn_dynamics::*;
use nalgebra::{DMatrix, Isometry3, Matrix3, Vector3};
use proptest::prelude::*;

fn robots() -> Vec<Model> {
    vec![
        Model::load("puma560").unwrap(),
        Model::load("crs_a460").unwrap(),
    ]
}

/// A random serial chain from DH rows with revolute and prismatic joints and random,
/// physically valid bodies (positive-definite inertia from a random rotation of random
/// principal moments satisfying the triangle inequality).
fn chain_strategy() -> impl Strategy<Value = Model> {
    let row = (
        any::<bool>(),
        (-0.5..0.5f64, -3.2..3.2f64, -0.5..0.5f64, -3.2..3.2f64),
        (0.1..5.0f64, prop::array::uniform3(-0.3..0.3f64)),
        (
            prop::array::uniform3(0.01..0.2f64),
            prop::array::uniform3(-3.2..3.2f64),
        ),
        (0.0..0.01f64, 0.0..0.01f64, 1.0..100.0f64),
    );
    prop::collection::vec(row, 1..8).prop_map(|rows| {
        let links = rows
            .into_iter()
            .enumerate()
            .map(
                |(i, (prismatic, (a, alpha, d, offset), (mass, com), (pm, rpy), (jm, b, g)))| {
                    let r = nalgebra::Rotation3::from_euler_angles(rpy[0], rpy[1], rpy[2]);
                    // principal moments from a "box": triangle inequality holds
                    let (x, y, z) = (pm[0], pm[1], pm[2]);
                    let d3 = Matrix3::from_diagonal(&Vector3::new(y + z, x + z, x + y)) * mass;
                    DhLink {
                        name: format!("j{i}"),
                        kind: if prismatic {
                            JointKind::Prismatic
                        } else {
                            JointKind::Revolute
                        },
                        a,
                        alpha,
                        d,
                        offset,
                        inertial: Inertial {
                            mass,
                            com: Vector3::from(com),
                            inertia: r.matrix() * d3 * r.matrix().transpose(),
                        },
                        limits: None,
                        velocity_limit: None,
                        drive: Drive {
                            gear_ratio: g,
                            motor_inertia: jm * 1e-3,
                            viscous: b * 1e-3,
                            coulomb: [0.01, -0.02],
                        },
                        motor: None,
                    }
                },
            )
            .collect();
        DhRobot {
            name: "random".into(),
            gravity: Vector3::new(0.3, -0.2, -9.81),
            base: Isometry3::translation(0.1, 0.0, 0.2),
            tool: Isometry3::translation(0.0, 0.0, 0.1),
            links,
            poses: Default::default(),
        }
        .build()
        .unwrap()
    })
}

fn state(n: usize, seed: &[f64]) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
    let take = |k: usize, s: f64| {
        (0..n)
            .map(|i| seed[(i + k * n) % seed.len()] * s)
            .collect::<Vec<_>>()
    };
    (take(0, 3.0), take(1, 2.0), take(2, 5.0))
}

/// FD(ID(q, qd, qdd)) == qdd, rigid and full.
fn check_fd_inverts_id(model: &Model, q: &[f64], qd: &[f64], qdd: &[f64]) {
    let n = model.dof();
    let mut ws = Workspace::new(model);
    let mut tau = vec![0.0; n];
    let mut back = vec![0.0; n];
    rne(model, &mut ws, q, qd, qdd, &mut tau).unwrap();
    forward_dynamics(model, &mut ws, q, qd, &tau, &mut back).unwrap();
    for i in 0..n {
        assert!(
            (back[i] - qdd[i]).abs() < 1e-8 * (1.0 + qdd[i].abs()),
            "rigid qdd[{i}] {} vs {}",
            back[i],
            qdd[i]
        );
    }
    inverse_dynamics(model, &mut ws, q, qd, qdd, &mut tau).unwrap();
    forward_dynamics_full(model, &mut ws, q, qd, &tau, &mut back).unwrap();
    for i in 0..n {
        assert!(
            (back[i] - qdd[i]).abs() < 1e-8 * (1.0 + qdd[i].abs()),
            "full qdd[{i}] {} vs {}",
            back[i],
            qdd[i]
        );
    }
}

/// Column j of M equals RNE(q, 0, e_j) - G(q); M symmetric positive definite.
fn check_crba_vs_rne(model: &Model, q: &[f64]) {
    let n = model.dof();
    let mut ws = Workspace::new(model);
    let mut m = DMatrix::zeros(n, n);
    mass_matrix(model, &mut ws, q, &mut m).unwrap();
    let zero = vec![0.0; n];
    let mut col = vec![0.0; n];
    let scale = m.abs().max().max(1e-12);
    for j in 0..n {
        let mut e = vec![0.0; n];
        e[j] = 1.0;
        rne_with_gravity(model, &mut ws, q, &zero, &e, &Vector3::zeros(), &mut col).unwrap();
        for i in 0..n {
            assert!(
                (m[(i, j)] - col[i]).abs() < 1e-12 * scale,
                "M[{i},{j}] {} vs RNE {}",
                m[(i, j)],
                col[i]
            );
        }
    }
    assert!((&m - m.transpose()).abs().max() <= 1e-14 * scale);
    // solve_mass inverts M: M (M^-1 b) = b.
    let b: Vec<f64> = (0..n).map(|i| 1.0 + i as f64).collect();
    let mut x = b.clone();
    solve_mass(model, &mut ws, q, &mut x, false).unwrap();
    let mx = &m * nalgebra::DVector::from_column_slice(&x);
    for i in 0..n {
        assert!(
            (mx[i] - b[i]).abs() < 1e-9 * (1.0 + b[i].abs()),
            "M M^-1 b [{i}]"
        );
    }
    let eig = m.clone().symmetric_eigenvalues();
    assert!(eig.min() > 0.0, "M not positive definite: {eig}");
}

/// dM/dt - 2 C(q, qd) is skew symmetric; C qd equals the Coriolis torque.
fn check_skew(model: &Model, q: &[f64], qd: &[f64]) {
    let n = model.dof();
    let mut ws = Workspace::new(model);
    let h = 1e-6;
    let qp: Vec<f64> = q.iter().zip(qd).map(|(a, b)| a + h * b).collect();
    let qm: Vec<f64> = q.iter().zip(qd).map(|(a, b)| a - h * b).collect();
    let (mut mp, mut mm, mut c) = (
        DMatrix::zeros(n, n),
        DMatrix::zeros(n, n),
        DMatrix::zeros(n, n),
    );
    mass_matrix(model, &mut ws, &qp, &mut mp).unwrap();
    mass_matrix(model, &mut ws, &qm, &mut mm).unwrap();
    let mdot = (mp - mm) / (2.0 * h);
    coriolis_matrix(model, &mut ws, q, qd, &mut c).unwrap();
    let s = &mdot - &c * 2.0;
    let scale = 1.0 + mdot.abs().max();
    assert!(
        (&s + s.transpose()).abs().max() < 1e-6 * scale,
        "dM/dt - 2C not skew: {}",
        &s + s.transpose()
    );
    let mut cqd = vec![0.0; n];
    coriolis_torque(model, &mut ws, q, qd, &mut cqd).unwrap();
    let prod = &c * nalgebra::DVector::from_column_slice(qd);
    for i in 0..n {
        assert!((prod[i] - cqd[i]).abs() < 1e-10 * (1.0 + cqd[i].abs()));
    }
}

/// Power balance (passivity, 2.25): d/dt (K + V) = qd^T tau for the rigid body.
fn check_power(model: &Model, q: &[f64], qd: &[f64], qdd: &[f64]) {
    let n = model.dof();
    let mut ws = Workspace::new(model);
    let mut tau = vec![0.0; n];
    rne(model, &mut ws, q, qd, qdd, &mut tau).unwrap();
    let power: f64 = qd.iter().zip(&tau).map(|(a, b)| a * b).sum();
    let h = 1e-5;
    let energy = |s: f64, ws: &mut Workspace| {
        // second-order Taylor state at time s
        let qs: Vec<f64> = (0..n)
            .map(|i| q[i] + s * qd[i] + 0.5 * s * s * qdd[i])
            .collect();
        let qds: Vec<f64> = (0..n).map(|i| qd[i] + s * qdd[i]).collect();
        kinetic_energy(model, ws, &qs, &qds).unwrap() + potential_energy(model, ws, &qs).unwrap()
    };
    let de = (energy(h, &mut ws) - energy(-h, &mut ws)) / (2.0 * h);
    assert!(
        (de - power).abs() < 1e-5 * (1.0 + power.abs()),
        "dE/dt {de} vs qd.tau {power}"
    );
}

#[test]
fn shipped_robots_satisfy_identities() {
    let mut seed = 0.123f64;
    let mut next = || {
        seed = (seed * 9301.0 + 0.49297).fract();
        seed * 2.0 - 1.0
    };
    for model in robots() {
        for _ in 0..50 {
            let v: Vec<f64> = (0..18).map(|_| next()).collect();
            let (q, qd, qdd) = state(model.dof(), &v);
            check_fd_inverts_id(&model, &q, &qd, &qdd);
            check_crba_vs_rne(&model, &q);
            check_skew(&model, &q, &qd);
            check_power(&model, &q, &qd, &qdd);
        }
    }
}

#[test]
fn edits_behave() {
    let model = Model::load("puma560").unwrap();
    let mut ws = Workspace::new(&model);
    let q = [0.1, 0.7, -0.4, 0.3, 0.9, -0.2];
    let qd = [0.5, -0.3, 0.2, 1.0, -0.7, 0.4];
    let qdd = [1.0, -2.0, 0.5, 0.3, -0.1, 2.0];
    let (mut a, mut b) = ([0.0; 6], [0.0; 6]);

    // +10 % inertial parameters: the rigid torque scales linearly (2.24).
    let scaled = model.with_inertial_scale(1.1).unwrap();
    rne(&model, &mut ws, &q, &qd, &qdd, &mut a).unwrap();
    rne(&scaled, &mut ws, &q, &qd, &qdd, &mut b).unwrap();
    for i in 0..6 {
        assert!((b[i] - 1.1 * a[i]).abs() < 1e-12 * (1.0 + a[i].abs()));
    }
    assert!(model.with_inertial_scale(-1.0).is_err());

    // A point payload at the tool adds -J_p^T m g to the gravity load, where J_p is the
    // position Jacobian of the payload point (independent of the merge).
    let offset = Vector3::new(0.0, 0.02, 0.05);
    let loaded = model.with_point_payload(2.0, offset).unwrap();
    gravity_torque(&model, &mut ws, &q, &mut a).unwrap();
    gravity_torque(&loaded, &mut ws, &q, &mut b).unwrap();
    let at_payload = model
        .with_tool_offset(Isometry3::translation(offset.x, offset.y, offset.z))
        .unwrap();
    let mut j = DMatrix::zeros(6, 6);
    jacobian(&at_payload, &mut ws, &q, &mut j).unwrap();
    let g = model.gravity();
    for i in 0..6 {
        let want = -(j[(0, i)] * g.x + j[(1, i)] * g.y + j[(2, i)] * g.z) * 2.0;
        assert!(
            (b[i] - a[i] - want).abs() < 1e-10,
            "joint {i}: {} vs {want}",
            b[i] - a[i]
        );
    }
    assert!(model.with_point_payload(-1.0, offset).is_err());

    // Friction removed: full ID = rigid + armature.
    let nf = model.without_friction();
    inverse_dynamics(&nf, &mut ws, &q, &qd, &qdd, &mut a).unwrap();
    rne(&nf, &mut ws, &q, &qd, &qdd, &mut b).unwrap();
    for (i, jt) in model.joints().iter().enumerate() {
        assert!((a[i] - b[i] - jt.drive.armature() * qdd[i]).abs() < 1e-12);
    }

    // Gravity only: inverse dynamics is G(q) whatever qd, qdd; FD refused.
    let go = model.gravity_only();
    inverse_dynamics(&go, &mut ws, &q, &qd, &qdd, &mut a).unwrap();
    gravity_torque(&model, &mut ws, &q, &mut b).unwrap();
    assert_eq!(a, b);
    let e = forward_dynamics(&go, &mut ws, &q, &qd, &a, &mut b).unwrap_err();
    assert!(matches!(e, DynamicsError::GravityOnly { .. }));
}

#[test]
fn bad_inputs_are_errors_not_panics() {
    let model = Model::load("puma560").unwrap();
    let mut ws = Workspace::new(&model);
    let ok = [0.1; 6];
    let mut tau = [0.0; 6];
    let mut nan = ok;
    nan[3] = f64::NAN;
    let e = rne(&model, &mut ws, &nan, &ok, &ok, &mut tau).unwrap_err();
    assert!(
        matches!(
            e,
            DynamicsError::NonFinite {
                name: "q",
                index: 3,
                ..
            }
        ),
        "{e}"
    );
    assert!(e.to_string().contains("q[3]"));
    let e = rne(&model, &mut ws, &ok, &ok[..4], &ok, &mut tau).unwrap_err();
    assert!(
        e.to_string().contains("`qd` has length 4, expected 6"),
        "{e}"
    );
    let e = rne(&model, &mut ws, &ok, &ok, &ok, &mut tau[..5]).unwrap_err();
    assert!(e.to_string().contains("`tau`"));
    let inf = [f64::INFINITY; 6];
    assert!(forward_dynamics(&model, &mut ws, &ok, &ok, &inf, &mut tau).is_err());
    let mut m = DMatrix::zeros(5, 6);
    assert!(
        mass_matrix(&model, &mut ws, &ok, &mut m)
            .unwrap_err()
            .to_string()
            .contains("5x6")
    );
    let mut j = DMatrix::zeros(6, 5);
    assert!(jacobian(&model, &mut ws, &ok, &mut j).is_err());
    let e = motor_voltages(&model, &mut ws, &ok, &ok, &ok, &mut tau).unwrap_err();
    assert!(
        matches!(e, DynamicsError::Missing { .. }),
        "the Puma has no motor constants: {e}"
    );
    let crs = Model::load("crs_a460").unwrap();
    let mut crs_ws = Workspace::new(&crs);
    let wrong = rne(&model, &mut crs_ws, &ok, &ok, &ok, &mut tau);
    assert!(wrong.is_ok(), "same dof workspaces are interchangeable");
    let small = DhRobot {
        name: "one".into(),
        gravity: Vector3::new(0.0, 0.0, -9.81),
        base: Isometry3::identity(),
        tool: Isometry3::identity(),
        links: vec![DhLink {
            name: "j".into(),
            kind: JointKind::Revolute,
            a: 1.0,
            alpha: 0.0,
            d: 0.0,
            offset: 0.0,
            inertial: Inertial::point_mass(1.0, Vector3::zeros()),
            limits: None,
            velocity_limit: None,
            drive: Drive::default(),
            motor: None,
        }],
        poses: Default::default(),
    }
    .build()
    .unwrap();
    let mut small_ws = Workspace::new(&small);
    assert!(matches!(
        rne(&model, &mut small_ws, &ok, &ok, &ok, &mut tau),
        Err(DynamicsError::WorkspaceMismatch {
            got: 1,
            expected: 6
        })
    ));
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 64, .. ProptestConfig::default() })]

    #[test]
    fn random_chains_satisfy_identities(
        model in chain_strategy(),
        seed in prop::collection::vec(-1.0..1.0f64, 24),
    ) {
        let (q, qd, qdd) = state(model.dof(), &seed);
        check_fd_inverts_id(&model, &q, &qd, &qdd);
        check_crba_vs_rne(&model, &q);
        check_skew(&model, &q, &qd);
        check_power(&model, &q, &qd, &qdd);
    }

    #[test]
    fn random_chains_survive_serde(model in chain_strategy()) {
        let text = serde_json::to_string(&model).unwrap();
        let back: Model = serde_json::from_str(&text).unwrap();
        let n = model.dof();
        let (mut wa, mut wb) = (Workspace::new(&model), Workspace::new(&back));
        let (q, qd, qdd) = state(n, &[0.3, -0.7, 0.2, 0.9]);
        let (mut a, mut b) = (vec![0.0; n], vec![0.0; n]);
        inverse_dynamics(&model, &mut wa, &q, &qd, &qdd, &mut a).unwrap();
        inverse_dynamics(&back, &mut wb, &q, &qd, &qdd, &mut b).unwrap();
        for i in 0..n {
            prop_assert!((a[i] - b[i]).abs() <= 1e-12 * (1.0 + a[i].abs()));
        }
    }
}

#[test]
fn reduced_model_locks_joints_exactly() {
    use invdyn_dynamics::edit::ReducedTool;
    let crs = Model::load("crs_a460").unwrap();
    let locked = [0.3, -0.5, 0.2];
    let red = crs.reduced(3, &locked, ReducedTool::Original).unwrap();
    assert_eq!(red.dof(), 3);
    assert!(red.has_motors());
    let mut wf = Workspace::new(&crs);
    let mut wr = Workspace::new(&red);
    let q = [0.4, 0.2, -0.7];
    let qd = [0.5, -1.0, 0.3];
    let qdd = [1.0, 2.0, -3.0];
    let full_state = |v: &[f64; 3], rest: [f64; 3]| [v[0], v[1], v[2], rest[0], rest[1], rest[2]];
    let (mut tf, mut tr) = ([0.0; 6], [0.0; 3]);
    // Locked joints held still: the first three torques are the same, and so is the tool.
    inverse_dynamics(
        &crs,
        &mut wf,
        &full_state(&q, locked),
        &full_state(&qd, [0.0; 3]),
        &full_state(&qdd, [0.0; 3]),
        &mut tf,
    )
    .unwrap();
    inverse_dynamics(&red, &mut wr, &q, &qd, &qdd, &mut tr).unwrap();
    for i in 0..3 {
        assert!(
            (tf[i] - tr[i]).abs() < 1e-10 * (1.0 + tf[i].abs()),
            "joint {i}: {} vs {}",
            tf[i],
            tr[i]
        );
    }
    let a = forward_kinematics(&crs, &mut wf, &full_state(&q, locked)).unwrap();
    let b = forward_kinematics(&red, &mut wr, &q).unwrap();
    assert!((a.to_homogeneous() - b.to_homogeneous()).abs().max() < 1e-12);
    // The wrist centre (origin of DH frame {4}) does not move with joints 4-6.
    let wrist = crs
        .reduced(3, &[0.0; 3], ReducedTool::LinkFrame(3))
        .unwrap();
    let mut ww = Workspace::new(&wrist);
    let c = forward_kinematics(&wrist, &mut ww, &q)
        .unwrap()
        .translation
        .vector;
    for rest in [[0.0; 3], [1.0, -0.7, 2.0]] {
        let p = link_pose(&crs, &mut wf, &full_state(&q, rest), 3)
            .unwrap()
            .translation
            .vector;
        assert!((p - c).norm() < 1e-12);
    }
    assert!(crs.reduced(0, &[], ReducedTool::Original).is_err());
    assert!(crs.reduced(3, &[0.0; 2], ReducedTool::Original).is_err());
    assert!(
        crs.reduced(3, &[0.0; 3], ReducedTool::LinkFrame(1))
            .is_err()
    );
}

#[test]
fn parameter_errors_edit_exactly_the_targets_named() {
    let model = Model::load("puma560").unwrap();
    let e = 0.05;
    let f = 1.0 + e;
    let all = model.with_parameter_error(e, ParameterError::ALL).unwrap();
    for (a, b) in model.joints().iter().zip(all.joints()) {
        assert_eq!(b.inertial.mass, a.inertial.mass * f);
        assert_eq!(b.inertial.com, a.inertial.com * f);
        assert_eq!(b.inertial.inertia, a.inertial.inertia * f);
        assert_eq!(b.drive.viscous, a.drive.viscous * f);
        assert_eq!(
            b.drive.coulomb,
            [a.drive.coulomb[0] * f, a.drive.coulomb[1] * f]
        );
        assert_eq!(b.drive.motor_inertia, a.drive.motor_inertia * f);
        assert_eq!(b.drive.gear_ratio, a.drive.gear_ratio);
    }
    // One target at a time: the rest of the model is unchanged.
    let only = |t: ParameterError| model.with_parameter_error(e, t).unwrap();
    let none = ParameterError::default();
    let com = only(ParameterError {
        centres_of_mass: true,
        ..none
    });
    let friction = only(ParameterError {
        friction: true,
        ..none
    });
    for ((a, c), fr) in model
        .joints()
        .iter()
        .zip(com.joints())
        .zip(friction.joints())
    {
        assert_eq!(c.inertial.mass, a.inertial.mass);
        assert_eq!(c.inertial.com, a.inertial.com * f);
        assert_eq!(c.drive, a.drive);
        assert_eq!(fr.inertial, a.inertial);
        assert_eq!(fr.drive.viscous, a.drive.viscous * f);
        assert_eq!(fr.drive.motor_inertia, a.drive.motor_inertia);
    }
    // `with_inertial_scale` is the mass-and-inertia edit; no error is the same model.
    let scaled = model.with_inertial_scale(f).unwrap();
    let edited = model
        .with_parameter_error(e, ParameterError::MASS_AND_INERTIA)
        .unwrap();
    for (a, b) in scaled.joints().iter().zip(edited.joints()) {
        assert_eq!(a.inertial, b.inertial);
    }
    assert_eq!(
        model
            .with_parameter_error(0.0, ParameterError::ALL)
            .unwrap()
            .joints(),
        model.joints()
    );
    // Out of range: named, never a panic.
    for bad in [-1.0, -2.0, f64::NAN, f64::INFINITY] {
        let err = model
            .with_parameter_error(bad, ParameterError::ALL)
            .unwrap_err()
            .to_string();
        assert!(err.contains("error"), "{err}");
    }
    let err = model
        .with_parameter_error(1e12, ParameterError::INERTIAL)
        .unwrap_err()
        .to_string();
    assert!(err.contains("makes"), "{err}");
}
