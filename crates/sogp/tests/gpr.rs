//! Exact GPR: hyperparameter learning, incremental updates, capacity, persistence.

mod common;

use common::{Rng, f2, row, targets, uniform_points};
use invdyn_sogp::{GpConfig, GpError, Gpr};

#[test]
fn learning_improves_the_evidence_and_the_fit() {
    let mut rng = Rng::new(21);
    let x = uniform_points(&mut rng, 120, 2, -2.0, 2.0);
    let y = targets(&mut rng, &x, 0.1, f2);
    let mut gp = Gpr::new(GpConfig::default(), 2, 1).unwrap();
    let report = gp.fit(&x, &y).unwrap();
    let r = report.optimisations[0].as_ref().unwrap();
    assert!(r.final_nlml < r.initial_nlml - 10.0, "{r:?}");
    assert!((gp.output(0).nlml() - r.final_nlml).abs() < 1e-8);
    let mut m = [0.0];
    let mut e = 0.0;
    for _ in 0..200 {
        let t = [rng.uniform(-2.0, 2.0), rng.uniform(-2.0, 2.0)];
        gp.predict_mean(&t, &mut m).unwrap();
        e += (m[0] - f2(&t)).powi(2);
    }
    assert!(e / 200.0 < 0.01, "mse {}", e / 200.0);
    let sn2 = gp.noise_variance(0);
    assert!(sn2 > 0.003 && sn2 < 0.03, "learned noise {sn2}, true 0.01");
}

#[test]
fn incremental_updates_equal_a_batch_fit_and_capacity_is_enforced() {
    let mut rng = Rng::new(22);
    let x = uniform_points(&mut rng, 40, 2, -2.0, 2.0);
    let y = targets(&mut rng, &x, 0.1, f2);
    let cfg = GpConfig {
        capacity: Some(40),
        lengthscales: Some(vec![0.8]),
        signal_variance: Some(1.0),
        noise_variance: Some(0.02),
        optimise: false,
        ..GpConfig::default()
    };
    let mut batch = Gpr::new(cfg.clone(), 2, 1).unwrap();
    batch.fit(&x, &y).unwrap();
    let mut inc = Gpr::new(cfg, 2, 1).unwrap();
    for i in 0..40 {
        inc.update(&row(&x, i), &[y[i]]).unwrap();
    }
    for _ in 0..20 {
        let t = [rng.uniform(-3.0, 3.0), rng.uniform(-3.0, 3.0)];
        let (mut m1, mut v1, mut m2, mut v2) = ([0.0], [0.0], [0.0], [0.0]);
        batch.predict(&t, &mut m1, &mut v1).unwrap();
        inc.predict(&t, &mut m2, &mut v2).unwrap();
        assert!((m1[0] - m2[0]).abs() < 1e-10 && (v1[0] - v2[0]).abs() < 1e-10);
    }
    let before = inc.to_json().unwrap();
    match inc.update(&[0.0, 0.0], &[0.0]) {
        Err(GpError::CapacityExhausted { capacity: 40, .. }) => {}
        other => panic!("{other:?}"),
    }
    assert!(inc.update(&[f64::NAN, 0.0], &[0.0]).is_err());
    assert_eq!(inc.to_json().unwrap(), before);
    // Loaded models predict identically.
    let loaded = Gpr::from_json(&before).unwrap();
    let t = [0.3, -0.7];
    let (mut m1, mut v1, mut m2, mut v2) = ([0.0], [0.0], [0.0], [0.0]);
    inc.predict(&t, &mut m1, &mut v1).unwrap();
    loaded.predict(&t, &mut m2, &mut v2).unwrap();
    assert_eq!((m1, v1), (m2, v2));
}
