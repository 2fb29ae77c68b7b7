//! Trajectories: each matches its equation; IK paths reproduce the task-space path; the
//! figure-8 of (6.1) fits the CRS A460's joint limits; numerical and analytic derivatives
//! agree; bad input is an error.
#![allow(clippy::needless_range_loop)]

use invdyn_dynamics::edit::ReducedTool;
use invdyn_dynamics::{Model, Workspace, forward_kinematics};
use invdyn_sim::SimError;
use invdyn_sim::trajectory::*;
use nalgebra::Vector3;

fn crs_wrist() -> Model {
    Model::load("crs_a460")
        .unwrap()
        .reduced(3, &[0.0; 3], ReducedTool::LinkFrame(3))
        .unwrap()
}

fn deg(v: f64) -> f64 {
    v.to_radians()
}

/// FK of every sample against the path: max position error (m).
fn path_error(model: &Model, traj: &JointTrajectory, path: &dyn TaskPath) -> (f64, f64) {
    let mut ws = Workspace::new(model);
    let (mut pe, mut oe) = (0.0f64, 0.0f64);
    for k in 0..traj.len() {
        let t = k as f64 * traj.dt();
        let pose = forward_kinematics(model, &mut ws, traj.sample(k).0).unwrap();
        pe = pe.max((pose.translation.vector - path.position(t)).norm());
        if let Some(r) = path.orientation(t) {
            oe = oe.max(pose.rotation.angle_to(&r));
        }
    }
    (pe, oe)
}

#[test]
fn figure8_follows_equation_4_1_and_6_1() {
    let f = Figure8::thesis_ch6(8.0);
    for k in 0..100 {
        let t = k as f64 * 0.0813;
        let tc = 8.0;
        let pi = std::f64::consts::PI;
        let want = Vector3::new(
            0.1 * (2.0 * pi * t / tc).sin() - 0.47,
            0.2 * (4.0 * pi * t / tc).cos(),
            0.29,
        );
        assert!((f.position(t) - want).norm() < 1e-15);
        // analytic derivatives against central differences of the position
        let h = 1e-5;
        let v = (f.position(t + h) - f.position(t - h)) / (2.0 * h);
        let a = (f.position(t + h) - 2.0 * f.position(t) + f.position(t - h)) / (h * h);
        assert!((f.velocity(t) - v).norm() < 1e-8);
        assert!((f.acceleration(t) - a).norm() < 1e-4);
    }
    let g = Figure8::thesis_ch4(1.57, Vector3::new(-0.3, 0.1, 0.0));
    assert!((g.position(0.0) - Vector3::new(-0.3, 0.1, 0.0)).norm() < 1e-15);
    assert!((g.period().unwrap() - 2.0 * std::f64::consts::PI / 1.57).abs() < 1e-12);
    let x_range: Vec<f64> = (0..400).map(|k| g.position(k as f64 * 0.01).x).collect();
    let (lo, hi) = x_range
        .iter()
        .fold((f64::MAX, f64::MIN), |(a, b), &x| (a.min(x), b.max(x)));
    assert!((hi - lo - 0.2).abs() < 1e-3, "width w8");
}

#[test]
fn printed_figure8_is_an_arch_and_lissajous_is_an_eight() {
    let tc = 8.0;
    let printed = Figure8::thesis_ch6(tc);
    let eight = printed.with_shape(Figure8Shape::Lissajous);
    // At T/12 and 5T/12 both curves are at the same x (sin = 1/2). The printed curve is
    // a function of x (an arch traced back and forth): the same y. The eight has two
    // branches there: y = +-(l/2) sin(60 deg) about its centre.
    let (a, b) = (tc / 12.0, 5.0 * tc / 12.0);
    for f in [&printed, &eight] {
        assert!((f.position(a).x - f.position(b).x).abs() < 1e-12);
    }
    assert!((printed.position(a).y - printed.position(b).y).abs() < 1e-12);
    let split = eight.position(a).y - eight.position(b).y;
    assert!((split - 0.4 * (std::f64::consts::PI / 3.0).sin()).abs() < 1e-12);
    // Same box: x in [-0.57, -0.37], y in [-0.2, 0.2]; the eight starts at its crossing.
    let p0 = eight.position(0.0);
    assert!((p0 - Vector3::new(-0.47, 0.0, 0.29)).norm() < 1e-12);
    for k in 0..800 {
        let p = eight.position(k as f64 * 0.01);
        assert!(p.x >= -0.57 - 1e-12 && p.x <= -0.37 + 1e-12);
        assert!(p.y >= -0.2 - 1e-12 && p.y <= 0.2 + 1e-12);
    }
    // Analytic derivatives against central differences of the position, both shapes.
    let h = 1e-5;
    for f in [&printed, &eight] {
        for k in 0..40 {
            let t = 0.2 * k as f64;
            let v = (f.position(t + h) - f.position(t - h)) / (2.0 * h);
            let a = (f.velocity(t + h) - f.velocity(t - h)) / (2.0 * h);
            assert!((v - f.velocity(t)).norm() < 1e-8, "velocity at {t}");
            assert!((a - f.acceleration(t)).norm() < 1e-7, "acceleration at {t}");
        }
    }
    // The eight is reachable at the CRS wrist centre within the joint limits.
    let model = crs_wrist();
    let traj = to_joint_space(
        &model,
        &eight,
        &[0.0, deg(58.0), deg(70.0)],
        &IkConversion::default(),
    )
    .unwrap();
    traj.check_limits(&model).unwrap();
    assert!(path_error(&model, &traj, &eight).0 < 1e-6);
}

#[test]
fn crs_figure8_is_reachable_within_limits_at_the_wrist_centre() {
    let model = crs_wrist();
    let path = Figure8::thesis_ch6(8.0);
    let seed = [0.0, deg(58.0), deg(70.0)];
    let traj = to_joint_space(&model, &path, &seed, &IkConversion::default()).unwrap();
    assert!(traj.is_periodic());
    assert_eq!(traj.len(), 8000);
    traj.check_limits(&model).unwrap();
    let (pe, _) = path_error(&model, &traj, &path);
    assert!(pe < 1e-6, "IK path error {pe} m");
    // Joint ranges against the independent solution in crates/dynamics/tests/data/crs_a460.json.
    let data: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../dynamics/tests/data/crs_a460.json"
        ))
        .unwrap(),
    )
    .unwrap();
    let w = &data["derived_checks"]["thesis_figure8_ik_3dof(q4=q5=q6=0)"]["wrist"];
    for i in 0..3 {
        let col = traj.column(Quantity::Position, i);
        let lo = col.iter().cloned().fold(f64::MAX, f64::min).to_degrees();
        let hi = col.iter().cloned().fold(f64::MIN, f64::max).to_degrees();
        let (rlo, rhi) = (
            w["q_min_deg"][i].as_f64().unwrap(),
            w["q_max_deg"][i].as_f64().unwrap(),
        );
        // The reference sampled the curve more coarsely than our 1 ms table, so its
        // extremes can be up to a few hundredths of a degree less extreme than ours.
        assert!(
            lo <= rlo + 1e-6 && hi >= rhi - 1e-6,
            "joint {i}: [{lo}, {hi}] inside [{rlo}, {rhi}]"
        );
        assert!(
            (lo - rlo).abs() < 0.05 && (hi - rhi).abs() < 0.05,
            "joint {i}: [{lo}, {hi}] vs [{rlo}, {rhi}]"
        );
    }
    // The periodic table closes on itself: the first sample follows the last smoothly.
    let (q0, qd0, _) = traj.sample(0);
    let (ql, _, _) = traj.sample(traj.len() - 1);
    for i in 0..3 {
        assert!((q0[i] - (ql[i] + qd0[i] * 1e-3)).abs() < 1e-6);
    }
}

#[test]
fn numerical_and_analytic_derivatives_agree() {
    let model = crs_wrist();
    let path = Figure8::thesis_ch6(5.0);
    let seed = [0.0, deg(58.0), deg(70.0)];
    let num = to_joint_space(&model, &path, &seed, &IkConversion::default()).unwrap();
    let ana = to_joint_space(
        &model,
        &path,
        &seed,
        &IkConversion {
            derivatives: Derivatives::Analytic,
            ..IkConversion::default()
        },
    )
    .unwrap();
    let (mut dv, mut da, mut vmax, mut amax) = (0.0f64, 0.0f64, 0.0f64, 0.0f64);
    for k in (0..num.len()).step_by(7) {
        let (_, v1, a1) = num.sample(k);
        let (_, v2, a2) = ana.sample(k);
        for i in 0..3 {
            dv = dv.max((v1[i] - v2[i]).abs());
            da = da.max((a1[i] - a2[i]).abs());
            vmax = vmax.max(v2[i].abs());
            amax = amax.max(a2[i].abs());
        }
    }
    // Central differences at 1 ms are second-order accurate: errors ~ h^2 q'''.
    assert!(
        dv < 1e-5 * (1.0 + vmax),
        "velocity mismatch {dv} (max {vmax})"
    );
    assert!(
        da < 1e-4 * (1.0 + amax),
        "acceleration mismatch {da} (max {amax})"
    );
}

/// A Puma configuration with the tool at a start point in front of the robot, and the
/// tool pose there.
///
/// (The thesis' Simulation I start `[-0.3, 0.1, 0]` of the MATLAB base frame, i.e.
/// `[-0.3, 0.1, 0.67183]` with our pedestal, lies at shoulder height 0.32 m from the
/// base axis: reaching it needs the elbow folded past its limit, q3 ~ -230 deg against
/// -225 deg; `unreachable_thesis_start_is_reported` checks that this is an error.)
fn puma_start(model: &Model) -> ([f64; 6], nalgebra::Isometry3<f64>) {
    use invdyn_dynamics::ik::{IkOptions, IkTarget, inverse_kinematics};
    let mut ws = Workspace::new(model);
    let seed = [0.0, 0.5, -2.5, 0.0, 0.5, 0.0];
    let mut q = [0.0; 6];
    let target = IkTarget::Position(Vector3::new(0.5, 0.1, 0.3));
    inverse_kinematics(
        model,
        &mut ws,
        &target,
        &seed,
        &IkOptions::default(),
        &mut q,
    )
    .unwrap();
    (q, forward_kinematics(model, &mut ws, &q).unwrap())
}

#[test]
fn unreachable_thesis_start_is_reported() {
    let model = Model::load("puma560").unwrap();
    let thesis = Figure8::thesis_ch4(1.57, Vector3::new(-0.3, 0.1, 0.67183));
    let conv = IkConversion {
        duration: Some(1.0),
        ..IkConversion::default()
    };
    let seed = [0.0, 0.5, -2.5, 0.0, 0.5, 0.0];
    assert!(matches!(
        to_joint_space(&model, &thesis, &seed, &conv),
        Err(SimError::Unreachable { index: 0, .. })
    ));
}

#[test]
fn puma_figure8_with_wrist_oscillation_reproduces_the_pose() {
    let model = Model::load("puma560").unwrap();
    let (seed, start) = puma_start(&model);
    let path = Figure8::thesis_ch4(std::f64::consts::FRAC_PI_2, start.translation.vector)
        .with_orientation(WristOscillation {
            base: start.rotation,
            axis: Vector3::x_axis(),
            amplitude: 0.2,
            angular_frequency: std::f64::consts::FRAC_PI_2,
        });
    let traj = to_joint_space(&model, &path, &seed, &IkConversion::default()).unwrap();
    assert!(traj.is_periodic());
    let (pe, oe) = path_error(&model, &traj, &path);
    assert!(pe < 1e-6 && oe < 1e-6, "pose error {pe} m, {oe} rad");
    // K_c = 1.57 (the thesis' 0.25 Hz) is not a whole number of milliseconds per cycle:
    // the table covers a requested duration instead and is not periodic.
    let thesis = Figure8::thesis_ch4(1.57, start.translation.vector);
    let conv = IkConversion {
        duration: Some(6.0),
        ..IkConversion::default()
    };
    let t2 = to_joint_space(&model, &thesis, &seed, &conv).unwrap();
    assert!(!t2.is_periodic());
    assert!(path_error(&model, &t2, &thesis).0 < 1e-6);
}

#[test]
fn pe_trajectory_matches_equation_4_2() {
    let pe = PersistentExcitation {
        a: vec![0.0, 0.5, -1.0],
        b: vec![0.1, 0.2, 0.05],
        w: 1.3,
        form: pe::PeForm::AsPrinted,
    };
    let traj = pe.tabulate(1e-3, 10.0).unwrap();
    for k in (0..traj.len()).step_by(97) {
        let t = k as f64 * 1e-3;
        let (q, qd, qdd) = traj.sample(k);
        for i in 0..3 {
            let s: f64 = (1..=3).map(|_| (1.3 * t).sin() + (2.6 * t).cos()).sum();
            assert!((q[i] - (pe.a[i] + pe.b[i] * s)).abs() < 1e-14);
        }
        if k > 0 && k + 1 < traj.len() {
            let (qp, _, _) = traj.sample(k + 1);
            let (qm, _, _) = traj.sample(k - 1);
            for i in 0..3 {
                assert!((qd[i] - (qp[i] - qm[i]) / 2e-3).abs() < 1e-5);
                assert!((qdd[i] - (qp[i] - 2.0 * q[i] + qm[i]) / 1e-6).abs() < 1e-3);
            }
        }
    }
    let h = PersistentExcitation {
        form: pe::PeForm::Harmonics { terms: 3 },
        ..pe.clone()
    };
    let (s, _, _) = h.waveform(0.7);
    let want: f64 = (1..=3)
        .map(|l| (l as f64 * 1.3 * 0.7).sin() + (2.0 * l as f64 * 1.3 * 0.7).cos())
        .sum();
    assert!((s - want).abs() < 1e-14);
    assert!(
        PersistentExcitation {
            w: 0.0,
            ..pe.clone()
        }
        .tabulate(1e-3, 1.0)
        .is_err()
    );
    assert!(
        PersistentExcitation { b: vec![0.1], ..pe }
            .tabulate(1e-3, 1.0)
            .is_err()
    );
}

#[test]
fn asterisk_has_eight_rays_with_smooth_strokes() {
    let model = Model::load("puma560").unwrap();
    let (seed, start) = puma_start(&model);
    let star = Asterisk {
        centre: start.translation.vector,
        radius: 0.1,
        stroke_time: 0.5,
        first_direction: 0.0,
        orientation: Some(start.rotation),
    };
    assert_eq!(star.period(), Some(8.0));
    for ray in 0..8 {
        let t_tip = (2 * ray + 1) as f64 * 0.5;
        let tip = star.position(t_tip) - star.centre;
        let a = ray as f64 * std::f64::consts::FRAC_PI_4;
        assert!(
            (tip - Vector3::new(0.1 * a.cos(), 0.1 * a.sin(), 0.0)).norm() < 1e-12,
            "ray {ray}"
        );
        assert!(star.velocity(t_tip).norm() < 1e-12 && star.velocity(t_tip + 0.5).norm() < 1e-12);
        assert!(star.acceleration(t_tip).norm() < 1e-9);
        assert!(
            (star.position(t_tip + 0.5) - star.centre).norm() < 1e-12,
            "back at the centre"
        );
    }
    let traj = to_joint_space(&model, &star, &seed, &IkConversion::default()).unwrap();
    let (pe, oe) = path_error(&model, &traj, &star);
    assert!(pe < 1e-6 && oe < 1e-6, "{pe} {oe}");
}

#[test]
fn babbling_is_seeded_smooth_and_inside_its_region() {
    let b = Babbling {
        lower: vec![-0.5, 0.2, -1.0],
        upper: vec![0.5, 1.0, 0.0],
        start: vec![0.0, 0.6, -0.5],
        points: 5,
        move_time: 0.5,
        dwell_time: 1.5,
        amplitude: vec![0.05, 0.05, 0.05],
        frequency: 1.0,
        seed: 42,
    };
    let t1 = b.tabulate(1e-3).unwrap();
    let t2 = b.tabulate(1e-3).unwrap();
    assert_eq!(t1, t2, "same seed, same trajectory");
    let t3 = Babbling {
        seed: 43,
        ..b.clone()
    }
    .tabulate(1e-3)
    .unwrap();
    assert_ne!(t1, t3);
    assert_eq!(t1.len(), 10_001);
    for k in 1..t1.len() - 1 {
        let (q, qd, qdd) = t1.sample(k);
        let (qp, _, _) = t1.sample(k + 1);
        let (qm, _, _) = t1.sample(k - 1);
        for i in 0..3 {
            assert!(q[i] >= b.lower[i] - 0.05 - 1e-12 && q[i] <= b.upper[i] + 0.05 + 1e-12);
            assert!(
                (qd[i] - (qp[i] - qm[i]) / 2e-3).abs() < 2e-4,
                "k {k} joint {i}"
            );
            // Minimum-jerk moves start with a jump in jerk (60 d / T^3, up to ~500 rad/s^3
            // here), which the second difference smears by ~h J / 6 ~ 0.1 rad/s^2.
            assert!(
                (qdd[i] - (qp[i] - 2.0 * q[i] + qm[i]) / 1e-6).abs() < 0.15,
                "k {k} joint {i}"
            );
        }
    }
    let (_, qd_end, _) = t1.sample(t1.len() - 1);
    assert!(qd_end.iter().all(|v| v.abs() < 1e-9), "ends at rest");
    assert!(
        Babbling {
            points: 0,
            ..b.clone()
        }
        .tabulate(1e-3)
        .is_err()
    );
    assert!(
        Babbling {
            lower: vec![1.0, 0.2, -1.0],
            ..b
        }
        .tabulate(1e-3)
        .is_err()
    );
}

#[test]
fn unreachable_and_out_of_limit_paths_are_errors() {
    let model = crs_wrist();
    let seed = [0.0, deg(58.0), deg(70.0)];
    let mut far = Figure8::thesis_ch6(8.0);
    far.start = Vector3::new(-1.5, 0.2, 0.29);
    match to_joint_space(&model, &far, &seed, &IkConversion::default()) {
        Err(SimError::Unreachable { index, .. }) => assert_eq!(index, 0),
        other => panic!("expected Unreachable, got {other:?}"),
    }
    // A joint-space table outside the limits is reported with sample and joint.
    let pe = PersistentExcitation {
        a: vec![0.0, 1.4, 0.0],
        b: vec![0.0, 0.1, 0.0],
        w: 1.0,
        form: Default::default(),
    };
    let traj = pe.tabulate(1e-3, 7.0).unwrap();
    match traj.check_limits(&model) {
        Err(SimError::OutsideLimits { joint, .. }) => assert_eq!(joint, 1),
        other => panic!("expected OutsideLimits, got {other:?}"),
    }
    let bad = IkConversion {
        dt: 0.0,
        ..IkConversion::default()
    };
    assert!(to_joint_space(&model, &Figure8::thesis_ch6(8.0), &seed, &bad).is_err());
    assert!(
        to_joint_space(
            &model,
            &Figure8::thesis_ch6(8.0),
            &seed[..2],
            &IkConversion::default()
        )
        .is_err()
    );
    assert!(
        JointTrajectory::from_samples(3, 1e-3, false, vec![0.0; 4], vec![0.0; 4], vec![0.0; 4])
            .is_err()
    );
    assert!(
        JointTrajectory::from_samples(1, 1e-3, false, vec![f64::NAN], vec![0.0], vec![0.0])
            .is_err()
    );
}
