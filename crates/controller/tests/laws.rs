//! Control laws in closed loop with the simulator: computed torque gives the linear
//! error dynamics (2.43); adaptive computed torque (3.2) learns; PD and feedforward.
#![allow(clippy::needless_range_loop)]

mod common;

use invdyn_controller::*;
use invdyn_dynamics::Model;
use invdyn_sim::trajectory::{JointTrajectory, PersistentExcitation};

fn plant_model() -> Model {
    Model::load("puma560").unwrap().without_coulomb()
}

fn hold(q: &[f64], len: usize) -> JointTrajectory {
    let n = q.len();
    JointTrajectory::tabulate(n, 1e-3, len, false, |_, qq, qd, qdd| {
        qq.copy_from_slice(q);
        qd.fill(0.0);
        qdd.fill(0.0);
    })
    .unwrap()
}

#[test]
fn computed_torque_with_the_exact_model_gives_the_chosen_error_dynamics() {
    let model = plant_model();
    let q_goal = [0.2, 0.6, -1.8, 0.3, 0.5, -0.2];
    let step = 0.1;
    let start: Vec<f64> = q_goal.iter().map(|q| q - step).collect();
    for (omega, zeta) in [(10.0f64, 1.0f64), (15.0, 0.5)] {
        let law = Law::ComputedTorque(Box::new(
            RbdModel::new(model.clone(), Output::Torque).unwrap(),
        ));
        let mut ctl = Controller::new(
            common::config(6, omega, zeta),
            law,
            None,
            Box::new(WallClock::default()),
        )
        .unwrap();
        let traj = hold(&q_goal, 1);
        // Track e(t) on every joint against the solution of e'' + 2 zeta w e' + w^2 e = 0,
        // e(0) = step, e'(0) = 0.
        let cfg = invdyn_sim::PlantConfig {
            coulomb: invdyn_sim::CoulombModel::Off,
            ..Default::default()
        };
        let mut plant = invdyn_sim::Plant::new(model.clone(), cfg).unwrap();
        plant.reset(&start, &[0.0; 6]).unwrap();
        let mut u = [0.0; 6];
        let mut worst = 0.0f64;
        for k in 0..1500 {
            let t = k as f64 * 1e-3;
            let want = if zeta == 1.0 {
                step * (1.0 + omega * t) * (-omega * t).exp()
            } else {
                let wd = omega * (1.0 - zeta * zeta).sqrt();
                step * (-zeta * omega * t).exp()
                    * ((wd * t).cos() + zeta * omega / wd * (wd * t).sin())
            };
            for i in 0..6 {
                worst = worst.max(((q_goal[i] - plant.q()[i]) - want).abs());
            }
            let (q, qd, qdd) = traj.sample(k);
            let (mq, mqd, mqdd) = (
                plant.q().to_vec(),
                plant.qd().to_vec(),
                plant.qdd().to_vec(),
            );
            ctl.tick(
                Reference { q, qd, qdd },
                Measured {
                    q: &mq,
                    qd: &mqd,
                    qdd: &mqdd,
                },
                &mut u,
            )
            .unwrap();
            plant.step(&u).unwrap();
        }
        assert!(
            worst < 0.02 * step,
            "omega {omega} zeta {zeta}: worst deviation {worst} vs 2 % of {step}"
        );
    }
}

fn pe() -> JointTrajectory {
    PersistentExcitation {
        a: vec![0.0, 0.8, -2.0, 0.0, 0.5, 0.0],
        b: vec![0.15, 0.1, 0.1, 0.2, 0.2, 0.2],
        w: 2.0,
        form: invdyn_sim::trajectory::PeForm::Harmonics { terms: 3 },
    }
    .tabulate(1e-3, 60.0)
    .unwrap()
}

#[test]
fn computed_torque_beats_pd_and_wrong_parameters_hurt() {
    let model = plant_model();
    let traj = pe();
    let ticks = 6000;
    let ct = |m: Model| {
        let law = Law::ComputedTorque(Box::new(RbdModel::new(m, Output::Torque).unwrap()));
        let mut ctl = Controller::new(
            common::config(6, 20.0, 1.0),
            law,
            None,
            Box::new(WallClock::default()),
        )
        .unwrap();
        common::run(&mut ctl, &model, &traj, ticks, 3000, None)
    };
    let exact = ct(model.clone());
    let wrong = ct(model
        .with_inertial_scale(1.3)
        .unwrap()
        .with_point_payload(-0.0, Default::default())
        .unwrap());
    let mut pd_cfg = common::config(6, 0.0, 0.0);
    pd_cfg.gains = Gains {
        kp: vec![400.0, 800.0, 400.0, 40.0, 40.0, 20.0],
        kd: vec![40.0, 80.0, 40.0, 4.0, 4.0, 2.0],
    };
    let mut pd = Controller::new(pd_cfg, Law::Pd, None, Box::new(WallClock::default())).unwrap();
    let pd = common::run(&mut pd, &model, &traj, ticks, 3000, None);
    let sum = |v: &[f64]| v.iter().sum::<f64>();
    assert!(
        sum(&exact) < sum(&wrong),
        "exact CT {exact:?} vs wrong CT {wrong:?}"
    );
    assert!(sum(&exact) < 0.2 * sum(&pd), "CT {exact:?} vs PD {pd:?}");
    assert!(
        exact.iter().all(|e| *e < 5e-4),
        "CT with the exact model tracks: {exact:?}"
    );
}

#[test]
fn adaptive_computed_torque_learns_the_parameters() {
    let model = plant_model();
    let traj = pe();
    let wrong = model.with_inertial_scale(1.3).unwrap();
    let ticks = 30_000;
    // CT with the wrong model, for reference.
    let law = Law::ComputedTorque(Box::new(
        RbdModel::new(wrong.clone(), Output::Torque).unwrap(),
    ));
    let mut ct = Controller::new(
        common::config(6, 20.0, 1.0),
        law,
        None,
        Box::new(WallClock::default()),
    )
    .unwrap();
    let ct_err = common::run(&mut ct, &model, &traj, ticks, 5000, None);
    let cfg = AdaptiveConfig {
        gamma: 0.5,
        ..AdaptiveConfig::default()
    };
    let adaptive = Adaptive::new(wrong.clone(), cfg).unwrap();
    let law = Law::Adaptive(Box::new(adaptive));
    let mut act = Controller::new(
        common::config(6, 20.0, 1.0),
        law,
        None,
        Box::new(WallClock::default()),
    )
    .unwrap();
    let act_err = common::run(&mut act, &model, &traj, ticks, 5000, None);
    let sum = |v: &[f64]| v.iter().sum::<f64>();
    assert!(
        sum(&act_err) < sum(&ct_err),
        "ACT {act_err:?} vs CT with wrong parameters {ct_err:?}"
    );
    // The torque error of the estimate along the trajectory shrinks (parameter error in
    // the identifiable directions).
    let Law::Adaptive(a) = act.law() else {
        unreachable!()
    };
    let torque_error = |m: &Model| {
        let mut ws = invdyn_dynamics::Workspace::new(m);
        let mut wt = invdyn_dynamics::Workspace::new(&model);
        let (mut a1, mut b1) = ([0.0; 6], [0.0; 6]);
        let mut s = 0.0;
        for k in (0..traj.len()).step_by(50) {
            let (q, qd, qdd) = traj.sample(k);
            invdyn_dynamics::inverse_dynamics(m, &mut ws, q, qd, qdd, &mut a1).unwrap();
            invdyn_dynamics::inverse_dynamics(&model, &mut wt, q, qd, qdd, &mut b1).unwrap();
            s += a1
                .iter()
                .zip(&b1)
                .map(|(x, y)| (x - y).powi(2))
                .sum::<f64>();
        }
        s.sqrt()
    };
    let before = torque_error(&wrong);
    let after = torque_error(a.estimate());
    eprintln!(
        "30 s PE: RMS error CT(wrong) {:.3e}, ACT {:.3e} rad (sum over joints); torque error of the estimate {before:.2} -> {after:.2} N m; rejected blocks {}",
        sum(&ct_err),
        sum(&act_err),
        a.rejected()
    );
    assert!(
        after < 0.5 * before,
        "torque error of the estimate: {before} -> {after}"
    );
}
