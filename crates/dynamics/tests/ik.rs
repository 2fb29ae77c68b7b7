//! Numerical inverse kinematics (Algorithm 1, damped (2.9)): round trips through forward
//! kinematics on the shipped robots, unreachable targets, joint limits, bad input.

use invdyn_dynamics::ik::{IkOptions, IkSolution, IkTarget, inverse_kinematics};
use invdyn_dynamics::{DynamicsError, Model, Workspace, forward_kinematics};
use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};

/// Position round-trip tolerance (m).
const POS_TOL: f64 = 1e-9;
/// Orientation round-trip tolerance (rad).
const ROT_TOL: f64 = 1e-9;

/// Small deterministic generator (64-bit LCG, Knuth's constants), uniform in [0, 1).
struct Lcg(u64);

impl Lcg {
    fn next(&mut self) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }

    fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.next()
    }
}

fn limits(model: &Model, i: usize) -> [f64; 2] {
    model.joints()[i]
        .limits
        .unwrap_or([-std::f64::consts::PI, std::f64::consts::PI])
}

/// A random configuration strictly inside the joint limits.
fn random_q(model: &Model, rng: &mut Lcg) -> Vec<f64> {
    (0..model.dof())
        .map(|i| {
            let [lo, hi] = limits(model, i);
            rng.range(lo, hi)
        })
        .collect()
}

/// `q` plus a perturbation of up to `amp` rad per joint.
fn perturb(q: &[f64], amp: f64, rng: &mut Lcg) -> Vec<f64> {
    q.iter().map(|v| v + rng.range(-amp, amp)).collect()
}

/// Rotation angle between two orientations, accurate for tiny angles:
/// `|R_a - R_b|_F = 2 sqrt(2) sin(theta / 2)`.
fn angle_between(a: &Isometry3<f64>, b: &Isometry3<f64>) -> f64 {
    let ra = a.rotation.to_rotation_matrix().into_inner();
    let rb = b.rotation.to_rotation_matrix().into_inner();
    let chord = (ra - rb).norm() / (2.0 * std::f64::consts::SQRT_2);
    2.0 * chord.min(1.0).asin()
}

fn within_limits(model: &Model, q: &[f64]) -> bool {
    model.joints().iter().zip(q).all(|(j, &v)| match j.limits {
        Some([lo, hi]) => v >= lo && v <= hi,
        None => true,
    })
}

struct Stats {
    iterations: Vec<usize>,
}

impl Stats {
    fn report(&self, what: &str) {
        let mut it = self.iterations.clone();
        it.sort_unstable();
        let mean = it.iter().sum::<usize>() as f64 / it.len() as f64;
        eprintln!(
            "{what}: {} solves, iterations min {} median {} mean {mean:.1} max {}",
            it.len(),
            it[0],
            it[it.len() / 2],
            it[it.len() - 1]
        );
    }
}

/// Solves `count` round trips `q -> FK -> IK(from q + perturbation) -> FK` and checks them.
fn round_trips(robot: &str, pose: bool, count: usize, amp: f64, seed: u64) -> Stats {
    let model = Model::load(robot).unwrap();
    let mut ws = Workspace::new(&model);
    let mut rng = Lcg(seed);
    let options = IkOptions::default();
    let n = model.dof();
    let mut q_out = vec![0.0; n];
    let mut iterations = Vec::new();
    for k in 0..count {
        let q_goal = random_q(&model, &mut rng);
        let goal = forward_kinematics(&model, &mut ws, &q_goal).unwrap();
        let target = if pose {
            IkTarget::Pose(goal)
        } else {
            IkTarget::Position(goal.translation.vector)
        };
        let q_init = perturb(&q_goal, amp, &mut rng);
        let sol = inverse_kinematics(&model, &mut ws, &target, &q_init, &options, &mut q_out)
            .unwrap_or_else(|e| {
                panic!("{robot} sample {k}: q_goal {q_goal:?} q_init {q_init:?}: {e}")
            });
        let got = forward_kinematics(&model, &mut ws, &q_out).unwrap();
        let dp = (got.translation.vector - goal.translation.vector).norm();
        assert!(dp <= POS_TOL, "{robot} sample {k}: position error {dp:e} m");
        assert!(sol.position_error <= options.position_tolerance);
        if pose {
            let da = angle_between(&got, &goal);
            assert!(
                da <= ROT_TOL,
                "{robot} sample {k}: orientation error {da:e} rad"
            );
            assert!(sol.orientation_error <= options.orientation_tolerance);
        } else {
            assert_eq!(sol.orientation_error, 0.0);
        }
        assert!(
            within_limits(&model, &q_out),
            "{robot} sample {k}: {q_out:?} outside the limits"
        );
        iterations.push(sol.iterations);
    }
    Stats { iterations }
}

#[test]
fn puma560_pose_round_trips() {
    let stats = round_trips("puma560", true, 50, 0.2, 1);
    stats.report("puma560 pose, perturbation 0.2 rad");
    assert!(stats.iterations.iter().all(|&i| i >= 1));
}

#[test]
fn puma560_position_round_trips() {
    round_trips("puma560", false, 50, 0.2, 2).report("puma560 position, perturbation 0.2 rad");
}

#[test]
fn crs_a460_position_round_trips() {
    round_trips("crs_a460", false, 50, 0.2, 3).report("crs_a460 position, perturbation 0.2 rad");
}

#[test]
fn crs_a460_pose_round_trips() {
    round_trips("crs_a460", true, 50, 0.2, 4).report("crs_a460 pose, perturbation 0.2 rad");
}

#[test]
fn puma560_large_orientation_error_near_pi() {
    // Wrist roll started ~3 rad away: the orientation error is close to pi, where the
    // log map needs the symmetric part of the rotation.
    let model = Model::load("puma560").unwrap();
    let mut ws = Workspace::new(&model);
    let q_goal = [0.3, 0.9, -2.4, 0.2, 0.7, -1.5];
    let goal = forward_kinematics(&model, &mut ws, &q_goal).unwrap();
    let mut q_init = q_goal;
    q_init[5] += 3.1;
    let mut q = [0.0; 6];
    let options = IkOptions {
        max_step: 4.0,
        ..IkOptions::default()
    };
    let sol = inverse_kinematics(
        &model,
        &mut ws,
        &IkTarget::Pose(goal),
        &q_init,
        &options,
        &mut q,
    )
    .unwrap();
    let got = forward_kinematics(&model, &mut ws, &q).unwrap();
    assert!((got.translation.vector - goal.translation.vector).norm() <= POS_TOL);
    assert!(angle_between(&got, &goal) <= ROT_TOL);
    eprintln!("near-pi start: {} iterations", sol.iterations);
}

#[test]
fn converged_start_takes_zero_iterations() {
    let model = Model::load("puma560").unwrap();
    let mut ws = Workspace::new(&model);
    let q_goal = model.pose("qn").unwrap().to_vec();
    let goal = forward_kinematics(&model, &mut ws, &q_goal).unwrap();
    let mut q = [0.0; 6];
    let sol = inverse_kinematics(
        &model,
        &mut ws,
        &IkTarget::Pose(goal),
        &q_goal,
        &IkOptions::default(),
        &mut q,
    )
    .unwrap();
    assert_eq!(sol.iterations, 0);
    assert_eq!(q.as_slice(), q_goal.as_slice());
}

#[test]
fn unreachable_targets_are_reported() {
    for robot in ["puma560", "crs_a460"] {
        let model = Model::load(robot).unwrap();
        let mut ws = Workspace::new(&model);
        let n = model.dof();
        let q_init = vec![0.1; n];
        let mut q = vec![0.0; n];
        let far = Vector3::new(5.0, 0.0, 0.5);
        let targets = [
            IkTarget::Position(far),
            IkTarget::Pose(Isometry3::from_parts(
                Translation3::from(far),
                UnitQuaternion::identity(),
            )),
        ];
        for target in targets {
            for respect_limits in [true, false] {
                let options = IkOptions {
                    respect_limits,
                    ..IkOptions::default()
                };
                let res = inverse_kinematics(&model, &mut ws, &target, &q_init, &options, &mut q);
                match res {
                    Err(DynamicsError::IkNotConverged {
                        iterations,
                        position_error,
                        ..
                    }) => {
                        assert!(iterations >= 1 && iterations <= options.max_iterations);
                        // The arm reaches about 1 m: at least 4 m remain.
                        assert!(position_error > 3.5, "{robot}: {position_error}");
                        // q holds the best iterate, and its reported error is true.
                        let got = forward_kinematics(&model, &mut ws, &q).unwrap();
                        let dp = (got.translation.vector - far).norm();
                        assert!((dp - position_error).abs() < 1e-9);
                    }
                    other => panic!("{robot}: expected IkNotConverged, got {other:?}"),
                }
            }
        }
    }
}

#[test]
fn too_few_iterations_is_an_error_not_a_wrong_answer() {
    let model = Model::load("puma560").unwrap();
    let mut ws = Workspace::new(&model);
    let q_goal = [0.3, 0.9, -2.4, 0.2, 0.7, -0.4];
    let goal = forward_kinematics(&model, &mut ws, &q_goal).unwrap();
    let q_init = [0.6, 0.6, -2.1, 0.5, 0.4, -0.1];
    let options = IkOptions {
        max_iterations: 2,
        ..IkOptions::default()
    };
    let mut q = [0.0; 6];
    let res = inverse_kinematics(
        &model,
        &mut ws,
        &IkTarget::Pose(goal),
        &q_init,
        &options,
        &mut q,
    );
    assert!(
        matches!(
            res,
            Err(DynamicsError::IkNotConverged { iterations: 2, .. })
        ),
        "{res:?}"
    );
}

#[test]
fn solutions_stay_within_joint_limits() {
    let model = Model::load("puma560").unwrap();
    let mut ws = Workspace::new(&model);
    let mut rng = Lcg(11);
    let n = model.dof();
    let mut q = vec![0.0; n];
    let mut converged = 0;
    for k in 0..50 {
        // Goals near the limits, starts up to 1 rad away and partly outside the limits.
        let q_goal: Vec<f64> = (0..n)
            .map(|i| {
                let [lo, hi] = limits(&model, i);
                if rng.next() < 0.5 {
                    lo + 0.05 * (hi - lo) * rng.next()
                } else {
                    hi - 0.05 * (hi - lo) * rng.next()
                }
            })
            .collect();
        let goal = forward_kinematics(&model, &mut ws, &q_goal).unwrap();
        let q_init = perturb(&q_goal, 1.0, &mut rng);
        for target in [
            IkTarget::Pose(goal),
            IkTarget::Position(goal.translation.vector),
        ] {
            let res = inverse_kinematics(
                &model,
                &mut ws,
                &target,
                &q_init,
                &IkOptions::default(),
                &mut q,
            );
            // Converged or not, every iterate is within the limits.
            assert!(within_limits(&model, &q), "sample {k}: {q:?}");
            if let Ok(IkSolution { .. }) = res {
                converged += 1;
                let got = forward_kinematics(&model, &mut ws, &q).unwrap();
                assert!((got.translation.vector - goal.translation.vector).norm() <= POS_TOL);
                if let IkTarget::Pose(_) = target {
                    assert!(angle_between(&got, &goal) <= ROT_TOL);
                }
            }
        }
    }
    // The goals are within the limits, so nearly every solve finds one.
    assert!(converged >= 80, "only {converged} of 100 converged");
}

#[test]
fn target_reachable_only_outside_limits() {
    // Joint 1 of the goal is beyond its limit (2.79 rad). With limits respected, IK must
    // either fail or return a different, in-limits configuration reaching the pose;
    // without them it finds the out-of-limits configuration.
    let model = Model::load("puma560").unwrap();
    let mut ws = Workspace::new(&model);
    let q_goal = [3.05, 0.9, -2.4, 0.2, 0.7, -0.4];
    let goal = forward_kinematics(&model, &mut ws, &q_goal).unwrap();
    let q_init = [2.9, 0.8, -2.3, 0.1, 0.8, -0.3];
    let target = IkTarget::Pose(goal);
    let mut q = [0.0; 6];
    let res = inverse_kinematics(
        &model,
        &mut ws,
        &target,
        &q_init,
        &IkOptions::default(),
        &mut q,
    );
    assert!(within_limits(&model, &q));
    match res {
        Err(DynamicsError::IkNotConverged { position_error, .. }) => {
            assert!(position_error > 1e-6)
        }
        Ok(_) => {
            let got = forward_kinematics(&model, &mut ws, &q).unwrap();
            assert!((got.translation.vector - goal.translation.vector).norm() <= POS_TOL);
            assert!(angle_between(&got, &goal) <= ROT_TOL);
        }
        Err(e) => panic!("unexpected error {e}"),
    }
    assert!(q[0] <= 2.792526803190927);

    let free = IkOptions {
        respect_limits: false,
        ..IkOptions::default()
    };
    inverse_kinematics(&model, &mut ws, &target, &q_init, &free, &mut q).unwrap();
    assert!(q[0] > 2.8, "expected the out-of-limits solution, got {q:?}");
    let got = forward_kinematics(&model, &mut ws, &q).unwrap();
    assert!((got.translation.vector - goal.translation.vector).norm() <= POS_TOL);
}

fn field_of(e: DynamicsError) -> String {
    match e {
        DynamicsError::InvalidParameter { field, .. } => field,
        DynamicsError::NonFinite { name, .. } => name.to_string(),
        DynamicsError::WrongLength { name, .. } => name.to_string(),
        other => panic!("unexpected error kind {other:?}"),
    }
}

#[test]
fn bad_input_is_an_error_naming_the_field() {
    let model = Model::load("puma560").unwrap();
    let mut ws = Workspace::new(&model);
    let q0 = [0.1; 6];
    let mut q = [0.0; 6];
    let ok_target = IkTarget::Position(Vector3::new(0.4, 0.1, 0.6));
    let opts = IkOptions::default();
    let mut run = |target: &IkTarget, q_init: &[f64], options: &IkOptions, q_out: &mut [f64]| {
        field_of(inverse_kinematics(&model, &mut ws, target, q_init, options, q_out).unwrap_err())
    };

    assert_eq!(run(&ok_target, &q0[..5], &opts, &mut q), "q_init");
    assert_eq!(run(&ok_target, &q0, &opts, &mut q[..4]), "q_out");
    let mut q_nan = q0;
    q_nan[2] = f64::NAN;
    assert_eq!(run(&ok_target, &q_nan, &opts, &mut q), "q_init");
    q_nan[2] = f64::INFINITY;
    assert_eq!(run(&ok_target, &q_nan, &opts, &mut q), "q_init");

    let nan_pos = IkTarget::Position(Vector3::new(0.4, f64::NAN, 0.6));
    assert_eq!(run(&nan_pos, &q0, &opts, &mut q), "target.position");
    let nan_pose = IkTarget::Pose(Isometry3::from_parts(
        Translation3::new(f64::NAN, 0.0, 0.5),
        UnitQuaternion::identity(),
    ));
    assert_eq!(run(&nan_pose, &q0, &opts, &mut q), "target.position");
    let bad_rot = IkTarget::Pose(Isometry3::from_parts(
        Translation3::new(0.4, 0.0, 0.5),
        UnitQuaternion::new_unchecked(nalgebra::Quaternion::new(f64::NAN, 0.0, 0.0, 0.0)),
    ));
    assert_eq!(run(&bad_rot, &q0, &opts, &mut q), "target.rotation");
    let non_unit = IkTarget::Pose(Isometry3::from_parts(
        Translation3::new(0.4, 0.0, 0.5),
        UnitQuaternion::new_unchecked(nalgebra::Quaternion::new(2.0, 0.0, 0.0, 0.0)),
    ));
    assert_eq!(run(&non_unit, &q0, &opts, &mut q), "target.rotation");

    let cases: [(IkOptions, &str); 9] = [
        (
            IkOptions {
                max_iterations: 0,
                ..opts
            },
            "options.max_iterations",
        ),
        (
            IkOptions {
                position_tolerance: 0.0,
                ..opts
            },
            "options.position_tolerance",
        ),
        (
            IkOptions {
                position_tolerance: -1e-9,
                ..opts
            },
            "options.position_tolerance",
        ),
        (
            IkOptions {
                position_tolerance: f64::NAN,
                ..opts
            },
            "options.position_tolerance",
        ),
        (
            IkOptions {
                orientation_tolerance: 0.0,
                ..opts
            },
            "options.orientation_tolerance",
        ),
        (
            IkOptions {
                damping: 0.0,
                ..opts
            },
            "options.damping",
        ),
        (
            IkOptions {
                damping: f64::INFINITY,
                ..opts
            },
            "options.damping",
        ),
        (
            IkOptions {
                max_step: 0.0,
                ..opts
            },
            "options.max_step",
        ),
        (
            IkOptions {
                max_step: -0.1,
                ..opts
            },
            "options.max_step",
        ),
    ];
    for (options, field) in cases {
        assert_eq!(run(&ok_target, &q0, &options, &mut q), field);
        assert_eq!(options.validate().map_err(field_of).unwrap_err(), field);
    }
}

/// The first three joints of the PUMA 560 (a square 3 x 3 position Jacobian, where the
/// damped step tends to Algorithm 1's `J^-1 e`).
fn puma_arm3() -> Model {
    let mut spec = Model::load("puma560").unwrap().into_spec();
    spec.joints.truncate(3);
    spec.poses.clear();
    Model::from_spec(spec).unwrap()
}

#[test]
fn three_joint_arm_position_round_trips() {
    let model = puma_arm3();
    let mut ws = Workspace::new(&model);
    let mut rng = Lcg(21);
    let mut q = [0.0; 3];
    for k in 0..50 {
        let q_goal = random_q(&model, &mut rng);
        let p = forward_kinematics(&model, &mut ws, &q_goal)
            .unwrap()
            .translation
            .vector;
        let q_init = perturb(&q_goal, 0.2, &mut rng);
        inverse_kinematics(
            &model,
            &mut ws,
            &IkTarget::Position(p),
            &q_init,
            &IkOptions::default(),
            &mut q,
        )
        .unwrap_or_else(|e| panic!("sample {k}: {e}"));
        let got = forward_kinematics(&model, &mut ws, &q)
            .unwrap()
            .translation
            .vector;
        assert!((got - p).norm() <= POS_TOL, "sample {k}");
    }
}

#[test]
fn workspace_of_another_model_is_rejected() {
    let puma = Model::load("puma560").unwrap();
    let mut ws3 = Workspace::new(&puma_arm3());
    let mut q = [0.0; 6];
    let target = IkTarget::Position(Vector3::new(0.4, 0.1, 0.6));
    let res = inverse_kinematics(
        &puma,
        &mut ws3,
        &target,
        &[0.2; 6],
        &IkOptions::default(),
        &mut q,
    );
    assert!(
        matches!(
            res,
            Err(DynamicsError::WorkspaceMismatch {
                got: 3,
                expected: 6
            })
        ),
        "{res:?}"
    );
}

#[test]
fn options_serde_round_trip_and_defaults() {
    let opts = IkOptions {
        max_iterations: 17,
        respect_limits: false,
        ..IkOptions::default()
    };
    let text = serde_json::to_string(&opts).unwrap();
    let back: IkOptions = serde_json::from_str(&text).unwrap();
    assert_eq!(back, opts);
    let partial: IkOptions = serde_json::from_str(r#"{"max_step": 0.1}"#).unwrap();
    assert_eq!(
        partial,
        IkOptions {
            max_step: 0.1,
            ..IkOptions::default()
        }
    );
    assert!(serde_json::from_str::<IkOptions>(r#"{"max_stepp": 0.1}"#).is_err());
    let d = IkOptions::default();
    assert!(d.position_tolerance <= 1e-10 && d.orientation_tolerance <= 1e-10);
    assert!(d.respect_limits);
}
