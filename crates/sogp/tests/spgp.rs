//! SPGP / FITC: equivalence with exact GPR, incremental mode, learning, priors, bad
//! input and persistence.

mod common;

use std::sync::Arc;

use common::{Rng, f2, row, targets, uniform_points};
use invdyn_sogp::{GpConfig, Gpr, LearnStatus, SharedPrior, Spgp};
use nalgebra::DMatrix;

fn fixed(capacity: usize) -> GpConfig {
    GpConfig {
        capacity: Some(capacity),
        lengthscales: Some(vec![0.8, 1.2]),
        signal_variance: Some(1.5),
        noise_variance: Some(0.05),
        noise_floor: 0.0,
        optimise: false,
        ..GpConfig::default()
    }
}

#[test]
fn pseudo_inputs_at_all_data_points_equal_exact_gpr() {
    let mut rng = Rng::new(11);
    let n = 25;
    let x = uniform_points(&mut rng, n, 2, -2.0, 2.0);
    let y = targets(&mut rng, &x, 0.1, f2);
    let cfg = GpConfig {
        jitter: Some(1e-12),
        ..fixed(n)
    };
    let mut spgp = Spgp::new(cfg.clone(), 2, 1).unwrap();
    spgp.fit(&x, &y).unwrap();
    assert_eq!(spgp.output(0).pseudo_inputs().len(), 2 * n);
    let mut gpr = Gpr::new(cfg, 2, 1).unwrap();
    gpr.fit(&x, &y).unwrap();
    for _ in 0..30 {
        let t = [rng.uniform(-3.0, 3.0), rng.uniform(-3.0, 3.0)];
        let (mut m1, mut v1, mut m2, mut v2) = ([0.0], [0.0], [0.0], [0.0]);
        spgp.predict(&t, &mut m1, &mut v1).unwrap();
        gpr.predict(&t, &mut m2, &mut v2).unwrap();
        assert!((m1[0] - m2[0]).abs() < 1e-7, "{} vs {}", m1[0], m2[0]);
        assert!((v1[0] - v2[0]).abs() < 1e-7, "{} vs {}", v1[0], v2[0]);
    }
}

#[test]
fn incremental_updates_equal_the_batch_posterior() {
    let mut rng = Rng::new(12);
    let x = uniform_points(&mut rng, 120, 2, -2.0, 2.0);
    let y = targets(&mut rng, &x, 0.1, f2);
    // 120 incremental updates of an empty model (its first 10 distinct samples become
    // the pseudo-inputs) versus the batch posterior of all 120 with those pseudo-inputs.
    let mut inc = Spgp::new(fixed(10), 2, 1).unwrap();
    for i in 0..120 {
        inc.update(&row(&x, i), &[y[i]]).unwrap();
    }
    assert_eq!(inc.stats().outputs[0].pseudo_inputs, 10);
    let z = inc.output(0).pseudo_inputs().to_vec();
    // Rebuild the same posterior in one go from the buffered samples.
    let mut batch = inc.clone();
    let d = 2;
    let xs: Vec<f64> = (0..120).flat_map(|i| row(&x, i)).collect();
    assert!(batch_posterior(&mut batch, &z, &xs, y.as_slice(), d));
    for _ in 0..20 {
        let t = [rng.uniform(-2.0, 2.0), rng.uniform(-2.0, 2.0)];
        let (mut m1, mut v1, mut m2, mut v2) = ([0.0], [0.0], [0.0], [0.0]);
        inc.predict(&t, &mut m1, &mut v1).unwrap();
        batch.predict(&t, &mut m2, &mut v2).unwrap();
        assert!((m1[0] - m2[0]).abs() < 1e-9 && (v1[0] - v2[0]).abs() < 1e-9);
    }
}

/// Rebuilds output 0 of `gp` from all samples with pseudo-inputs `z`.
fn batch_posterior(gp: &mut Spgp, z: &[f64], xs: &[f64], ys: &[f64], d: usize) -> bool {
    // Only through the public single-output API.
    let mut out = gp.output(0).clone();
    out.set_pseudo_inputs(z, z.len() / d);
    let ok = out.fit_posterior(xs, ys, ys.len());
    let json = gp.to_json().unwrap();
    let mut v: serde_json::Value = serde_json::from_str(&json).unwrap();
    v["outputs"][0] = serde_json::to_value(&out).unwrap();
    *gp = Spgp::from_json(&v.to_string()).unwrap();
    ok
}

#[test]
fn joint_learning_improves_the_fitc_likelihood_and_the_fit() {
    let mut rng = Rng::new(13);
    let x = uniform_points(&mut rng, 300, 2, -2.0, 2.0);
    let y = targets(&mut rng, &x, 0.1, f2);
    let cfg = GpConfig {
        capacity: Some(12),
        max_iterations: 30,
        ..GpConfig::default()
    };
    let mut gp = Spgp::new(cfg.clone(), 2, 1).unwrap();
    let report = gp.fit(&x, &y).unwrap();
    let r = report.optimisations[0].as_ref().unwrap();
    assert!(r.final_nlml < r.initial_nlml - 10.0, "{r:?}");
    let mut fixed_gp = Spgp::new(
        GpConfig {
            optimise: false,
            ..cfg
        },
        2,
        1,
    )
    .unwrap();
    fixed_gp.fit(&x, &y).unwrap();
    let (mut e1, mut e0) = (0.0, 0.0);
    let mut m = [0.0];
    for _ in 0..200 {
        let t = [rng.uniform(-2.0, 2.0), rng.uniform(-2.0, 2.0)];
        gp.predict_mean(&t, &mut m).unwrap();
        e1 += (m[0] - f2(&t)).powi(2);
        fixed_gp.predict_mean(&t, &mut m).unwrap();
        e0 += (m[0] - f2(&t)).powi(2);
    }
    assert!(e1 < 0.5 * e0, "learned {e1}, initial {e0}");
    assert!(e1 / 200.0 < 0.01, "mse {}", e1 / 200.0);
    // The noise stays at or above its floor and near the true 0.01.
    let sn2 = gp.noise_variance(0);
    assert!(
        sn2 >= gp.config().noise_floor && sn2 > 1e-3 && sn2 < 0.05,
        "{sn2}"
    );
}

#[test]
fn incremental_mode_reoptimises_in_bounded_steps() {
    let mut rng = Rng::new(14);
    let cfg = GpConfig {
        capacity: Some(8),
        window: Some(150),
        max_iterations: 10,
        // One whole FITC evaluation per step (the budgeted split is tested below).
        learn_step_flops: 0,
        ..GpConfig::default()
    };
    let mut gp = Spgp::new(cfg, 2, 1).unwrap();
    let mut swaps = 0;
    for i in 0..1500 {
        let x = [rng.uniform(-2.0, 2.0), rng.uniform(-2.0, 2.0)];
        gp.update(&x, &[f2(&x) + 0.1 * rng.normal()]).unwrap();
        if i % 2 == 0
            && let Some((_, LearnStatus::Swapped)) = gp.learn_step()
        {
            swaps += 1;
        }
    }
    assert!(swaps >= 1);
    let mut e = 0.0;
    let mut m = [0.0];
    for _ in 0..100 {
        let t = [rng.uniform(-2.0, 2.0), rng.uniform(-2.0, 2.0)];
        gp.predict_mean(&t, &mut m).unwrap();
        e += (m[0] - f2(&t)).powi(2);
    }
    assert!(e / 100.0 < 0.02, "mse {}", e / 100.0);
}

#[test]
fn prior_without_data_bad_input_and_persistence() {
    let prior: SharedPrior = Arc::new(|x: &[f64], m: &mut [f64]| m[0] = 10.0 + x[0]);
    let gp = Spgp::new(fixed(5), 2, 1).unwrap().with_prior(prior.clone());
    let (mut m, mut v) = ([0.0], [0.0]);
    gp.predict(&[0.5, 0.5], &mut m, &mut v).unwrap();
    assert_eq!((m[0], v[0]), (10.5, 1.5));

    let mut rng = Rng::new(15);
    let x = uniform_points(&mut rng, 50, 2, -2.0, 2.0);
    let y = targets(&mut rng, &x, 0.1, |x| 10.0 + x[0] + f2(x));
    let mut gp = Spgp::new(
        GpConfig {
            capacity: Some(6),
            max_iterations: 5,
            ..GpConfig::default()
        },
        2,
        1,
    )
    .unwrap()
    .with_prior(prior.clone());
    gp.fit(&x, &y).unwrap();
    let before = gp.to_json().unwrap();
    assert!(gp.update(&[f64::NAN, 0.0], &[1.0]).is_err());
    assert!(gp.update(&[0.0, 0.0], &[f64::NEG_INFINITY]).is_err());
    assert!(gp.update(&[0.0, 0.0, 0.0], &[1.0]).is_err());
    assert!(
        gp.fit(&DMatrix::zeros(3, 2), &DMatrix::zeros(2, 1))
            .is_err()
    );
    assert!(
        gp.fit(
            &DMatrix::from_element(3, 2, f64::NAN),
            &DMatrix::zeros(3, 1)
        )
        .is_err()
    );
    assert_eq!(gp.to_json().unwrap(), before);

    let mut loaded = Spgp::from_json(&before).unwrap();
    loaded.set_prior(Some(prior));
    for _ in 0..20 {
        let t = [rng.uniform(-3.0, 3.0), rng.uniform(-3.0, 3.0)];
        let (mut m1, mut v1, mut m2, mut v2) = ([0.0], [0.0], [0.0], [0.0]);
        gp.predict(&t, &mut m1, &mut v1).unwrap();
        loaded.predict(&t, &mut m2, &mut v2).unwrap();
        assert_eq!((m1, v1), (m2, v2));
    }
}

/// Bounded learning steps from the first sample on: pseudo-inputs are still being added
/// while an evaluation spans several steps (it began with fewer of them). Nothing may
/// fail, and the optimisation must finish and improve the buffer's likelihood.
#[test]
fn bounded_learning_steps_while_pseudo_inputs_are_added() {
    let mut rng = Rng::new(17);
    let n = 600;
    let x = uniform_points(&mut rng, n, 2, -2.0, 2.0);
    let y = targets(&mut rng, &x, 0.05, f2);
    let cfg = GpConfig {
        capacity: Some(20),
        window: Some(200),
        max_iterations: 5,
        learn_step_flops: 2_000,
        ..GpConfig::default()
    };
    let mut gp = Spgp::new(cfg, 2, 1).unwrap();
    let mut finished = 0;
    for i in 0..n {
        gp.update(&row(&x, i), &[y[i]]).unwrap();
        for _ in 0..20 {
            if let Some((_, s)) = gp.learn_step()
                && matches!(s, LearnStatus::Swapped | LearnStatus::Kept)
            {
                finished += 1;
            }
        }
    }
    assert!(finished >= 1, "no optimisation finished");
    let st = &gp.stats().outputs[0];
    assert!(st.learning_runs >= 1 && st.pseudo_inputs == 20, "{st:?}");
    let rep = gp.output(0).last_report().expect("a report");
    assert!(rep.final_nlml <= rep.initial_nlml, "{rep:?}");
}
