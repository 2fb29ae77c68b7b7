//! The regressor form `tau = Y(q, qd, qdd) theta` (2.24): equal to the inverse dynamics on
//! the independent reference states and on random states, consistent with
//! `Model::with_parameters`, and strict about bad input.

mod common;

use common::{assert_close, read_json, vecf};
use invdyn_dynamics::regressor::{
    DRIVE_PARAMS_PER_JOINT, PARAMS_PER_LINK, n_parameters, parameters, regressor,
};
use invdyn_dynamics::*;
use nalgebra::{DMatrix, Isometry3, Matrix3, Translation3, UnitQuaternion, Vector3};
use proptest::prelude::*;

const ABS: f64 = 1e-9;
const REL: f64 = 1e-9;

fn theta_of(model: &Model) -> Vec<f64> {
    let mut theta = vec![0.0; n_parameters(model)];
    parameters(model, &mut theta).unwrap();
    theta
}

/// `Y[:, cols] theta[cols]`, summed in plain loops (independent of nalgebra's product).
fn y_times(y: &DMatrix<f64>, theta: &[f64], cols: std::ops::Range<usize>) -> Vec<f64> {
    (0..y.nrows())
        .map(|i| cols.clone().map(|c| y[(i, c)] * theta[c]).sum())
        .collect()
}

struct Eval {
    model: Model,
    ws: Workspace,
    y: DMatrix<f64>,
    theta: Vec<f64>,
    tau: Vec<f64>,
}

impl Eval {
    fn new(model: Model) -> Self {
        let n = model.dof();
        Self {
            ws: Workspace::new(&model),
            y: DMatrix::from_element(n, n_parameters(&model), f64::NAN),
            theta: theta_of(&model),
            tau: vec![0.0; n],
            model,
        }
    }

    /// Checks `Y theta == inverse_dynamics` and `Y_inertial pi == rne`; returns `Y theta`.
    fn check(&mut self, what: &str, q: &[f64], qd: &[f64], qdd: &[f64]) -> Vec<f64> {
        let n = self.model.dof();
        regressor(&self.model, &mut self.ws, q, qd, qdd, &mut self.y).unwrap();
        let full = y_times(&self.y, &self.theta, 0..n_parameters(&self.model));
        inverse_dynamics(&self.model, &mut self.ws, q, qd, qdd, &mut self.tau).unwrap();
        assert_close(&format!("{what}: Y theta"), &full, &self.tau, ABS, REL);
        let rigid = y_times(&self.y, &self.theta, 0..PARAMS_PER_LINK * n);
        rne(&self.model, &mut self.ws, q, qd, qdd, &mut self.tau).unwrap();
        assert_close(&format!("{what}: Y_I pi"), &rigid, &self.tau, ABS, REL);
        full
    }
}

fn check_reference(name: &str, file: &str, min_states: usize) {
    let refd = read_json(file);
    let mut ev = Eval::new(Model::load(name).unwrap());
    let n = ev.model.dof();
    let count = refd["q"].as_array().unwrap().len();
    assert!(count >= min_states, "{file}: only {count} states");
    for k in 0..count {
        let q = vecf(&refd["q"][k]);
        let qd = vecf(&refd["qd"][k]);
        let qdd = vecf(&refd["qdd"][k]);
        let what = format!("{name} sample {k}");
        let full = ev.check(&what, &q, &qd, &qdd);
        // Directly against the independent toolbox's values.
        assert_close(
            &format!("{what}: tau_full"),
            &full,
            &vecf(&refd["tau_full"][k]),
            ABS,
            REL,
        );
        let rigid = y_times(&ev.y, &ev.theta, 0..PARAMS_PER_LINK * n);
        assert_close(
            &format!("{what}: tau_rigid"),
            &rigid,
            &vecf(&refd["tau_rigid"][k]),
            ABS,
            REL,
        );
    }
}

#[test]
fn puma560_reference_states() {
    check_reference("puma560", "puma560_reference.json", 200);
}

#[test]
fn crs_a460_reference_states() {
    check_reference("crs_a460", "crs_a460_reference.json", 100);
}

#[test]
fn layout_and_structure() {
    let model = Model::load("puma560").unwrap();
    let n = model.dof();
    assert_eq!(PARAMS_PER_LINK, 10);
    assert_eq!(DRIVE_PARAMS_PER_JOINT, 4);
    assert_eq!(n_parameters(&model), 14 * n);
    let theta = theta_of(&model);
    for (i, j) in model.joints().iter().enumerate() {
        assert_eq!(&theta[10 * i..10 * i + 10], &j.inertial.parameters());
        let d = &theta[10 * n + 4 * i..10 * n + 4 * i + 4];
        let [cp, cn] = j.drive.joint_coulomb();
        assert_eq!(d, &[j.drive.armature(), j.drive.joint_viscous(), cp, cn]);
    }
    // The PUMA has real armature and friction on every joint.
    assert!(theta[10 * n..].iter().all(|v| *v != 0.0));

    let mut ws = Workspace::new(&model);
    let mut y = DMatrix::from_element(n, 14 * n, f64::NAN);
    let q = [0.3, -0.7, 1.1, 0.4, -0.9, 2.0];
    let qd = [0.5, -0.2, 0.0, 1.5, -2.0, 0.7];
    let qdd = [1.0, -2.0, 3.0, -0.5, 0.25, 4.0];
    regressor(&model, &mut ws, &q, &qd, &qdd, &mut y).unwrap();
    assert!(y.iter().all(|v| v.is_finite()));
    for i in 0..n {
        // Joint i does not feel the links before it.
        for c in 0..10 * i {
            assert_eq!(y[(i, c)], 0.0, "Y[{i}, {c}] (link {}) must be 0", c / 10);
        }
        // A point mass at the origin of body i makes no moment about joint i's axis.
        assert_eq!(y[(i, 10 * i)], 0.0);
        for k in 0..n {
            let c = 10 * n + 4 * k;
            let want: [f64; 4] = if i == k {
                [
                    qdd[i],
                    qd[i],
                    (qd[i] > 0.0) as u8 as f64,
                    (qd[i] < 0.0) as u8 as f64,
                ]
            } else {
                [0.0; 4]
            };
            let got = [y[(i, c)], y[(i, c + 1)], y[(i, c + 2)], y[(i, c + 3)]];
            assert_eq!(got, want, "row {i}, drive columns of joint {k}");
        }
    }
    // Joint 2 has qd = 0: both Coulomb columns are zero.
    assert_eq!(y[(2, 10 * n + 8 + 2)], 0.0);
    assert_eq!(y[(2, 10 * n + 8 + 3)], 0.0);
}

/// `Y` depends on the kinematics only: the regressor of one model times the parameters of
/// an edited model (payload, +10 % inertia, no friction) gives the edited model's torques.
#[test]
fn regressor_is_independent_of_the_parameters() {
    let model = Model::load("puma560").unwrap();
    let n = model.dof();
    let mut ws = Workspace::new(&model);
    let mut y = DMatrix::zeros(n, 14 * n);
    let mut tau = vec![0.0; n];
    let q = [0.1, -1.2, 0.8, -0.3, 1.4, -2.2];
    let qd = [-0.4, 0.9, 1.3, -1.1, 0.6, -0.8];
    let qdd = [2.0, -1.0, 0.5, 3.0, -4.0, 1.5];
    regressor(&model, &mut ws, &q, &qd, &qdd, &mut y).unwrap();
    let edits = [
        (
            "payload",
            model
                .with_point_payload(2.5, Vector3::new(0.05, -0.02, 0.1))
                .unwrap(),
        ),
        ("inertial x1.1", model.with_inertial_scale(1.1).unwrap()),
        ("inertial x0.8", model.with_inertial_scale(0.8).unwrap()),
        ("no friction", model.without_friction()),
        ("no armature", model.without_armature()),
    ];
    for (what, edited) in &edits {
        let theta = theta_of(edited);
        inverse_dynamics(edited, &mut ws, &q, &qd, &qdd, &mut tau).unwrap();
        assert_close(what, &y_times(&y, &theta, 0..14 * n), &tau, ABS, REL);
        // The edit really changes the torque (so the check above can fail).
        let mut base = vec![0.0; n];
        inverse_dynamics(&model, &mut ws, &q, &qd, &qdd, &mut base).unwrap();
        let diff: f64 = base.iter().zip(&tau).map(|(a, b)| (a - b).abs()).sum();
        assert!(diff > 1e-3, "{what}: edit changed nothing ({diff})");
    }
}

#[test]
fn scaling_theta_matches_with_inertial_scale() {
    for name in ["puma560", "crs_a460"] {
        let model = Model::load(name).unwrap();
        let n = model.dof();
        let scaled = model.with_inertial_scale(1.1).unwrap();
        let mut ws = Workspace::new(&model);
        let mut y = DMatrix::zeros(n, 14 * n);
        let mut tau = vec![0.0; n];
        let mut theta = theta_of(&model);
        for v in &mut theta[..10 * n] {
            *v *= 1.1;
        }
        let q: Vec<f64> = (0..n).map(|i| 0.3 * i as f64 - 0.5).collect();
        let qd: Vec<f64> = (0..n).map(|i| 0.7 - 0.25 * i as f64).collect();
        let qdd: Vec<f64> = (0..n).map(|i| 1.5 * (i as f64).sin() + 0.2).collect();
        regressor(&model, &mut ws, &q, &qd, &qdd, &mut y).unwrap();
        rne(&scaled, &mut ws, &q, &qd, &qdd, &mut tau).unwrap();
        assert_close(
            &format!("{name} 1.1 pi"),
            &y_times(&y, &theta, 0..10 * n),
            &tau,
            ABS,
            REL,
        );
        let m = model.with_parameters(&theta).unwrap();
        let mut want = vec![0.0; n];
        inverse_dynamics(&scaled, &mut ws, &q, &qd, &qdd, &mut want).unwrap();
        inverse_dynamics(&m, &mut ws, &q, &qd, &qdd, &mut tau).unwrap();
        assert_close(
            &format!("{name} with_parameters(1.1 pi)"),
            &tau,
            &want,
            ABS,
            REL,
        );
    }
}

#[test]
fn with_parameters_round_trip() {
    for name in ["puma560", "crs_a460"] {
        let model = Model::load(name).unwrap();
        let n = model.dof();
        let theta = theta_of(&model);
        let back = model.with_parameters(&theta).unwrap();
        assert_close(
            &format!("{name} theta round trip"),
            &theta_of(&back),
            &theta,
            1e-12,
            1e-12,
        );
        for (a, b) in model.joints().iter().zip(back.joints()) {
            assert_eq!(a.drive.gear_ratio, b.drive.gear_ratio);
            assert_eq!(a.placement, b.placement);
            assert_eq!(a.motor, b.motor);
        }
        let refd = read_json(&format!("{name}_reference.json"));
        let mut ws = Workspace::new(&model);
        let (mut t0, mut t1) = (vec![0.0; n], vec![0.0; n]);
        for k in 0..20 {
            let q = vecf(&refd["q"][k]);
            let qd = vecf(&refd["qd"][k]);
            let qdd = vecf(&refd["qdd"][k]);
            inverse_dynamics(&model, &mut ws, &q, &qd, &qdd, &mut t0).unwrap();
            inverse_dynamics(&back, &mut ws, &q, &qd, &qdd, &mut t1).unwrap();
            assert_close(&format!("{name} sample {k}"), &t1, &t0, ABS, REL);
        }
    }
}

/// Parameters of a different, valid robot are accepted and take effect.
#[test]
fn with_parameters_changes_the_model() {
    let model = Model::load("crs_a460").unwrap();
    let n = model.dof();
    let mut theta = theta_of(&model);
    // Heavier link 1 (mass and everything with it), more friction on joint 0.
    for v in &mut theta[10..20] {
        *v *= 1.7;
    }
    theta[10 * n + 1] *= 2.0;
    theta[10 * n + 2] += 0.5;
    theta[10 * n + 3] -= 0.25;
    let m = model.with_parameters(&theta).unwrap();
    assert!((m.joints()[1].inertial.mass - 1.7 * model.joints()[1].inertial.mass).abs() < 1e-12);
    let g = model.joints()[0].drive.gear_ratio;
    let c0 = model.joints()[0].drive.coulomb;
    assert!((m.joints()[0].drive.coulomb[0] - (c0[0] + 0.5 / g.abs())).abs() < 1e-12);
    assert!((m.joints()[0].drive.coulomb[1] - (c0[1] - 0.25 / g.abs())).abs() < 1e-12);
    let mut ws = Workspace::new(&model);
    let mut y = DMatrix::zeros(n, 14 * n);
    let mut tau = vec![0.0; n];
    let q: Vec<f64> = (0..n).map(|i| 0.2 + 0.1 * i as f64).collect();
    let qd: Vec<f64> = (0..n)
        .map(|i| if i % 2 == 0 { 0.8 } else { -0.6 })
        .collect();
    let qdd: Vec<f64> = (0..n).map(|i| -1.0 + 0.5 * i as f64).collect();
    regressor(&model, &mut ws, &q, &qd, &qdd, &mut y).unwrap();
    inverse_dynamics(&m, &mut ws, &q, &qd, &qdd, &mut tau).unwrap();
    assert_close(
        "edited theta",
        &y_times(&y, &theta, 0..14 * n),
        &tau,
        ABS,
        REL,
    );
}

fn err_text(r: Result<Model>) -> String {
    r.expect_err("must be rejected").to_string()
}

#[test]
fn with_parameters_rejects_invalid_theta() {
    let model = Model::load("puma560").unwrap();
    let n = model.dof();
    let theta = theta_of(&model);
    let edit = |k: usize, v: f64| {
        let mut t = theta.clone();
        t[k] = v;
        t
    };
    // Negative mass of link 2.
    let e = err_text(model.with_parameters(&edit(20, -1.0)));
    assert!(e.contains("theta[20]") && e.contains("mass"), "{e}");
    // Inertia not positive semi-definite (Izz of link 3 very negative).
    let e = err_text(model.with_parameters(&edit(39, -5.0)));
    assert!(
        e.contains("theta[34..40]") && e.contains("semi-definite"),
        "{e}"
    );
    // A first moment so large that the inertia about the COM has a negative eigenvalue
    // (the inertia about the origin is unchanged and still positive): link 4's COM far away.
    let e = err_text(model.with_parameters(&edit(41, 50.0)));
    assert!(
        e.contains("theta[40..50]") && e.contains("centre of mass"),
        "{e}"
    );
    // Zero mass with a non-zero first moment (link 1).
    let mut t = theta.clone();
    t[10] = 0.0;
    t[11] = 0.1;
    let e = err_text(model.with_parameters(&t));
    assert!(e.contains("theta[11..14]"), "{e}");
    // Negative armature, viscous, Tc+; positive Tc-.
    for (o, what) in [(0, "armature"), (1, "viscous"), (2, "Tc+")] {
        let k = 10 * n + 4 * 3 + o;
        let e = err_text(model.with_parameters(&edit(k, -0.1)));
        assert!(
            e.contains(&format!("theta[{k}]")) && e.contains(what),
            "{e}"
        );
    }
    let k = 10 * n + 4 * 5 + 3;
    let e = err_text(model.with_parameters(&edit(k, 0.1)));
    assert!(
        e.contains(&format!("theta[{k}]")) && e.contains("Tc-"),
        "{e}"
    );
    // Non-finite and wrong length.
    let e = model.with_parameters(&edit(7, f64::NAN)).unwrap_err();
    assert!(
        matches!(
            e,
            DynamicsError::NonFinite {
                name: "theta",
                index: 7,
                ..
            }
        ),
        "{e}"
    );
    assert!(matches!(
        model.with_parameters(&theta[..14 * n - 1]).unwrap_err(),
        DynamicsError::WrongLength { name: "theta", .. }
    ));
    // Boundary values are valid: zero friction and armature, Tc- = 0.
    let mut t = theta.clone();
    for v in &mut t[10 * n..] {
        *v = 0.0;
    }
    model.with_parameters(&t).unwrap();
}

#[test]
fn bad_input_is_an_error() {
    let model = Model::load("puma560").unwrap();
    let n = model.dof();
    let mut ws = Workspace::new(&model);
    let mut y = DMatrix::zeros(n, 14 * n);
    let q = vec![0.1; n];
    let qd = vec![0.2; n];
    let qdd = vec![0.3; n];
    regressor(&model, &mut ws, &q, &qd, &qdd, &mut y).unwrap();

    let wrong_len = |e: DynamicsError, which: &str| {
        assert!(
            matches!(e, DynamicsError::WrongLength { name, .. } if name == which),
            "{e}"
        );
    };
    wrong_len(
        regressor(&model, &mut ws, &q[..5], &qd, &qdd, &mut y).unwrap_err(),
        "q",
    );
    wrong_len(
        regressor(&model, &mut ws, &q, &[0.0; 7], &qdd, &mut y).unwrap_err(),
        "qd",
    );
    wrong_len(
        regressor(&model, &mut ws, &q, &qd, &[], &mut y).unwrap_err(),
        "qdd",
    );
    let mut bad = qd.clone();
    bad[3] = f64::NAN;
    assert!(matches!(
        regressor(&model, &mut ws, &q, &bad, &qdd, &mut y).unwrap_err(),
        DynamicsError::NonFinite {
            name: "qd",
            index: 3,
            ..
        }
    ));
    let mut bad = q.clone();
    bad[0] = f64::INFINITY;
    assert!(matches!(
        regressor(&model, &mut ws, &bad, &qd, &qdd, &mut y).unwrap_err(),
        DynamicsError::NonFinite { name: "q", .. }
    ));
    let mut bad = qdd.clone();
    bad[5] = f64::NEG_INFINITY;
    assert!(matches!(
        regressor(&model, &mut ws, &q, &qd, &bad, &mut y).unwrap_err(),
        DynamicsError::NonFinite { name: "qdd", .. }
    ));
    for (r, c) in [(n, 10 * n), (n + 1, 14 * n), (14 * n, n), (0, 0)] {
        let mut y_bad = DMatrix::zeros(r, c);
        assert!(
            matches!(
                regressor(&model, &mut ws, &q, &qd, &qdd, &mut y_bad).unwrap_err(),
                DynamicsError::WrongShape { name: "y", .. }
            ),
            "{r}x{c}"
        );
    }
    // A workspace of another robot.
    let crs = Model::load("crs_a460").unwrap();
    if crs.dof() != n {
        let mut ws_crs = Workspace::new(&crs);
        assert!(matches!(
            regressor(&model, &mut ws_crs, &q, &qd, &qdd, &mut y).unwrap_err(),
            DynamicsError::WorkspaceMismatch { .. }
        ));
    }
    // Gravity-only model: its inverse dynamics is G(q), not Y theta.
    let g_only = model.gravity_only();
    assert!(matches!(
        regressor(&g_only, &mut ws, &q, &qd, &qdd, &mut y).unwrap_err(),
        DynamicsError::GravityOnly { .. }
    ));
    // parameters() with a wrong-length output.
    let mut short = vec![0.0; 14 * n - 1];
    assert!(matches!(
        parameters(&model, &mut short).unwrap_err(),
        DynamicsError::WrongLength { name: "theta", .. }
    ));
    let mut long = vec![0.0; 14 * n + 1];
    assert!(parameters(&model, &mut long).is_err());
}

/// A chain that exercises what the shipped robots do not: prismatic joints, placements with
/// arbitrary rotations and offsets, full inertia tensors, a tilted gravity, an
/// asymmetric Coulomb friction and a negative gear ratio.
fn exotic_chain() -> Model {
    let kinds = [
        JointKind::Revolute,
        JointKind::Prismatic,
        JointKind::Revolute,
        JointKind::Prismatic,
        JointKind::Revolute,
    ];
    let joints = kinds
        .iter()
        .enumerate()
        .map(|(i, &kind)| {
            let t = i as f64;
            let placement = Isometry3::from_parts(
                Translation3::new(0.1 + 0.05 * t, -0.2 * t.sin(), 0.3 - 0.04 * t),
                UnitQuaternion::from_euler_angles(0.4 * t - 0.3, 0.7 - 0.2 * t, 1.1 * t),
            );
            let a = Matrix3::new(0.3, 0.02 * t, -0.01, 0.01, 0.2, 0.03, -0.02, 0.01 * t, 0.25);
            let inertial = Inertial {
                mass: 1.0 + 0.6 * t,
                com: Vector3::new(0.05 * t - 0.1, 0.08, -0.03 * t),
                inertia: a * a.transpose(),
            };
            let mut j = JointSpec::revolute(&format!("j{i}"), placement, inertial);
            j.kind = kind;
            j.drive = Drive {
                gear_ratio: if i % 2 == 0 { 50.0 + t } else { -30.0 },
                motor_inertia: 1e-4 * (1.0 + t),
                viscous: 2e-3 * (1.0 + t),
                coulomb: [0.01 * (1.0 + t), -0.015 * (1.0 + t)],
            };
            j
        })
        .collect();
    Model::from_spec(ModelSpec {
        name: "exotic".into(),
        gravity: Vector3::new(1.5, -2.0, -9.5),
        base: Isometry3::from_parts(
            Translation3::new(0.0, 0.0, 0.5),
            UnitQuaternion::from_euler_angles(0.2, -0.1, 0.3),
        ),
        tool: Isometry3::identity(),
        joints,
        poses: Default::default(),
        gravity_only: false,
    })
    .unwrap()
}

fn state_strategy(n: usize) -> impl Strategy<Value = (Vec<f64>, Vec<f64>, Vec<f64>)> {
    (
        prop::collection::vec(-3.2f64..3.2, n),
        prop::collection::vec(-3.0f64..3.0, n),
        prop::collection::vec(-10.0f64..10.0, n),
    )
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(200))]

    #[test]
    fn puma560_random_states((q, qd, qdd) in state_strategy(6)) {
        let mut ev = Eval::new(Model::load("puma560").unwrap());
        ev.check("puma560 random", &q, &qd, &qdd);
    }

    #[test]
    fn crs_a460_random_states(
        (q, qd, qdd) in state_strategy(Model::load("crs_a460").unwrap().dof()),
    ) {
        let mut ev = Eval::new(Model::load("crs_a460").unwrap());
        ev.check("crs_a460 random", &q, &qd, &qdd);
    }

    #[test]
    fn exotic_chain_random_states((mut q, mut qd, qdd) in state_strategy(5)) {
        // Prismatic coordinates in metres; one velocity exactly zero now and then.
        q[1] *= 0.1;
        q[3] *= 0.1;
        if qd[0] > 2.0 {
            qd[2] = 0.0;
        }
        let mut ev = Eval::new(exotic_chain());
        ev.check("exotic random", &q, &qd, &qdd);
    }
}

/// The exotic chain's Coulomb columns differ between directions (and the check would fail
/// if the `Tc+` and `Tc-` columns were swapped).
#[test]
fn exotic_chain_coulomb_direction() {
    let mut ev = Eval::new(exotic_chain());
    let q = [0.3, 0.05, -0.4, 0.1, 1.0];
    let qdd = [0.5; 5];
    let pos = ev.check("exotic +", &q, &[0.5; 5], &qdd);
    let neg = ev.check("exotic -", &q, &[-0.5; 5], &qdd);
    let zero = ev.check("exotic 0", &q, &[0.0; 5], &qdd);
    assert!(pos.iter().zip(&neg).all(|(a, b)| (a - b).abs() > 1e-6));
    assert!(zero.iter().all(|v| v.is_finite()));
}

#[test]
fn try_set_parameters_updates_in_place_or_refuses() {
    use invdyn_dynamics::regressor::{n_parameters, parameters};
    let model = Model::load("puma560").unwrap();
    let target = model.with_inertial_scale(1.2).unwrap().without_coulomb();
    let mut theta = vec![0.0; n_parameters(&target)];
    parameters(&target, &mut theta).unwrap();
    let mut est = model.clone();
    assert!(est.try_set_parameters(&theta));
    let mut ws = Workspace::new(&model);
    let (q, qd, qdd) = (
        [0.3, -0.5, 0.8, 0.1, 0.4, -0.2],
        [0.5, 0.3, -0.7, 1.0, 0.2, 0.1],
        [1.0, -1.0, 0.5, 2.0, -0.3, 0.7],
    );
    let (mut a, mut b) = ([0.0; 6], [0.0; 6]);
    inverse_dynamics(&est, &mut ws, &q, &qd, &qdd, &mut a).unwrap();
    inverse_dynamics(&target, &mut ws, &q, &qd, &qdd, &mut b).unwrap();
    for i in 0..6 {
        assert!(
            (a[i] - b[i]).abs() < 1e-10 * (1.0 + b[i].abs()),
            "joint {i}"
        );
    }
    // Invalid: negative mass of link 2, or a positive Tc-: refused, model unchanged.
    let before = est.clone();
    let mut bad = theta.clone();
    bad[20] = -1.0;
    assert!(!est.try_set_parameters(&bad));
    let mut bad = theta.clone();
    bad[60 + 3] = 0.5;
    assert!(!est.try_set_parameters(&bad));
    assert!(!est.try_set_parameters(&theta[..10]));
    let mut nan = theta.clone();
    nan[5] = f64::NAN;
    assert!(!est.try_set_parameters(&nan));
    assert_eq!(est, before);
}
