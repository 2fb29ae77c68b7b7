//! Learned control: with the RBD prior and no data, the learned feedforward equals the
//! RBD feedforward to first order (LWPR, Algorithm 4) or exactly (GP prior mean, 5.3).
#![allow(clippy::needless_range_loop)]

use invdyn_controller::*;
use invdyn_dynamics::{Model, Workspace, inverse_dynamics};
use invdyn_lwpr::{Lwpr, LwprConfig};
use invdyn_sogp::{GpConfig, Sogp};

fn rbd_torque(model: &Model, x: &[f64]) -> Vec<f64> {
    let mut ws = Workspace::new(model);
    let mut t = vec![0.0; 6];
    inverse_dynamics(model, &mut ws, &x[..6], &x[6..12], &x[12..], &mut t).unwrap();
    t
}

#[test]
fn lwpr_with_the_rbd_prior_starts_as_its_first_order_expansion() {
    let model = Model::load("puma560").unwrap();
    let prior = RbdPrior::new(model.clone(), Output::Torque).unwrap();
    let mut lwpr = Lwpr::new(LwprConfig::default(), 18, 6).unwrap();
    lwpr.set_shared_prior(lwpr_prior(&prior));
    let mut m = LwprModel::new(lwpr);
    let x0: Vec<f64> = [
        0.1, 0.7, -1.9, 0.2, 0.4, -0.3, 0.5, -0.2, 0.3, 0.1, 0.25, -0.4, 1.0, -0.5, 0.8, 0.2, -0.1,
        0.3,
    ]
    .to_vec();
    let mut y = vec![0.0; 6];
    m.predict(&x0, &mut y).unwrap(); // creates the receptive fields at x0
    let t0 = rbd_torque(&model, &x0);
    for i in 0..6 {
        assert!(
            (y[i] - t0[i]).abs() < 1e-6 * (1.0 + t0[i].abs()),
            "at the centre, joint {i}: {} vs {}",
            y[i],
            t0[i]
        );
    }
    // Away from the centre the error is second order: halving the step quarters it.
    // (Every qd is away from zero and stays so: across qd = 0 the Coulomb jump makes the
    // true torque discontinuous, which no expansion follows.)
    let dir: Vec<f64> = (0..18).map(|k| ((k * 7 % 5) as f64 - 2.0) * 0.3).collect();
    let err = |h: f64, m: &mut LwprModel| {
        let x: Vec<f64> = x0.iter().zip(&dir).map(|(a, d)| a + h * d).collect();
        let mut y = vec![0.0; 6];
        m.predict(&x, &mut y).unwrap();
        let t = rbd_torque(&model, &x);
        y.iter()
            .zip(&t)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max)
    };
    let (e1, e2) = (err(0.02, &mut m), err(0.01, &mut m));
    assert!(e1 > 0.0 && e2 > 0.0);
    let ratio = e1 / e2;
    assert!(
        (3.0..5.0).contains(&ratio),
        "error ratio {ratio} (e1 {e1}, e2 {e2}): not second order"
    );

    // In a feedforward controller, the first tick at a new reference equals RBD FF.
    let cfg = ControllerConfig {
        period_s: 1e-3,
        gains: Gains {
            kp: vec![100.0; 6],
            kd: vec![10.0; 6],
        },
        fallback_gains: None,
        limits: vec![500.0; 6],
        max_model_output: None,
        schedule: Schedule {
            learn: false,
            ..Schedule::default()
        },
    };
    let mut lwpr = Lwpr::new(LwprConfig::default(), 18, 6).unwrap();
    lwpr.set_shared_prior(lwpr_prior(&prior));
    let mut learned = Controller::new(
        cfg.clone(),
        Law::Feedforward(Box::new(LwprModel::new(lwpr))),
        None,
        Box::new(WallClock::default()),
    )
    .unwrap();
    let mut rbd = Controller::new(
        cfg,
        Law::Feedforward(Box::new(
            RbdModel::new(model.clone(), Output::Torque).unwrap(),
        )),
        None,
        Box::new(WallClock::default()),
    )
    .unwrap();
    let (q, qd, qdd) = (&x0[..6], &x0[6..12], &x0[12..]);
    let mq = [0.11, 0.69, -1.9, 0.2, 0.41, -0.3];
    let (mut a, mut b) = ([0.0; 6], [0.0; 6]);
    learned
        .tick(
            Reference { q, qd, qdd },
            Measured { q: &mq, qd, qdd },
            &mut a,
        )
        .unwrap();
    rbd.tick(
        Reference { q, qd, qdd },
        Measured { q: &mq, qd, qdd },
        &mut b,
    )
    .unwrap();
    for i in 0..6 {
        assert!(
            (a[i] - b[i]).abs() < 1e-6 * (1.0 + b[i].abs()),
            "joint {i}: {} vs {}",
            a[i],
            b[i]
        );
    }
}

#[test]
fn sogp_with_the_gravity_prior_predicts_the_prior_without_data() {
    let model = Model::load("puma560").unwrap().gravity_only();
    let prior = RbdPrior::new(model.clone(), Output::Torque).unwrap();
    let cfg = GpConfig {
        capacity: Some(35),
        ..GpConfig::default()
    };
    let mut sogp = Sogp::new(cfg, 18, 6).unwrap();
    sogp.set_prior(Some(gp_prior(&prior)));
    let mut m = SogpModel::new(sogp);
    let x: Vec<f64> = (0..18).map(|k| 0.1 * k as f64 - 0.5).collect();
    let mut y = vec![0.0; 6];
    m.predict(&x, &mut y).unwrap();
    let g = rbd_torque(&model, &x);
    for i in 0..6 {
        assert!((y[i] - g[i]).abs() < 1e-12 * (1.0 + g[i].abs()));
    }
}
