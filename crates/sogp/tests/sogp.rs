//! The sparse online GP: equivalence with exact GPR, the update algebra, deletion,
//! numerical robustness, bad input, priors and persistence.

mod common;

use std::sync::Arc;

use common::{Rng, f2, max_diff, row, targets, uniform_points};
use invdyn_sogp::{
    ExactGp, GpConfig, Gpr, Hyperparameters, KernelKind, Sogp, SogpSettings, SparseOnlineGp,
    StepKind,
};

fn settings(capacity: usize, novelty: f64) -> SogpSettings {
    SogpSettings {
        capacity,
        novelty,
        eta_scaling: true,
        rebuild_every: 0,
        jitter: 1e-8,
        window: 0,
    }
}

fn hp2() -> Hyperparameters {
    Hyperparameters::new(KernelKind::SeArd, 2, &[0.7, 1.1], 1.3, 0.05, 0.0).unwrap()
}

#[test]
fn unlimited_capacity_equals_exact_gpr() {
    let mut rng = Rng::new(1);
    let n = 40;
    let x = uniform_points(&mut rng, n, 2, -2.0, 2.0);
    let y = targets(&mut rng, &x, 0.1, f2);
    let mut sogp = SparseOnlineGp::new(hp2(), settings(n, 0.0));
    let mut xs = Vec::new();
    for i in 0..n {
        let xi = row(&x, i);
        assert_eq!(sogp.update(&xi, y[i]), StepKind::Full);
        xs.extend_from_slice(&xi);
    }
    let mut gp = ExactGp::new(hp2(), n);
    gp.set_data(&xs, y.as_slice()).unwrap();
    // alpha = K_y^{-1} y, C = -K_y^{-1}.
    assert!(
        max_diff(sogp.alpha(), gp.alpha()) < 1e-10,
        "{}",
        max_diff(sogp.alpha(), gp.alpha())
    );
    let neg: Vec<f64> = gp.precision().iter().map(|v| -v).collect();
    assert!(max_diff(&sogp.c_matrix(), &neg) < 1e-10);
    for i in 0..50 {
        let t = [rng.uniform(-3.0, 3.0), rng.uniform(-3.0, 3.0)];
        let (m1, v1) = sogp.predict(&t);
        let (m2, v2) = gp.predict(&t);
        assert!(
            (m1 - m2).abs() < 1e-10 && (v1 - v2).abs() < 1e-10,
            "point {i}"
        );
        assert_eq!(sogp.predict_mean(&t), m1);
    }
}

#[test]
fn multi_output_wrappers_agree_with_unlimited_capacity() {
    let mut rng = Rng::new(2);
    let n = 30;
    let x = uniform_points(&mut rng, n, 2, -2.0, 2.0);
    let y = targets(&mut rng, &x, 0.1, f2);
    let cfg = GpConfig {
        capacity: Some(n),
        novelty: 0.0,
        lengthscales: Some(vec![0.7, 1.1]),
        signal_variance: Some(1.3),
        noise_variance: Some(0.05),
        noise_floor: 0.0,
        optimise: false,
        norm_in: Some(vec![2.0, 0.5]),
        norm_out: Some(vec![3.0]),
        ..GpConfig::default()
    };
    let prior: invdyn_sogp::SharedPrior = Arc::new(|x: &[f64], m: &mut [f64]| m[0] = 0.3 * x[0]);
    let mut sogp = Sogp::new(cfg.clone(), 2, 1)
        .unwrap()
        .with_prior(prior.clone());
    for i in 0..n {
        sogp.update(&row(&x, i), &[y[i]]).unwrap();
    }
    let mut gpr = Gpr::new(cfg, 2, 1).unwrap().with_prior(prior);
    gpr.fit(&x, &y).unwrap();
    for _ in 0..20 {
        let t = [rng.uniform(-3.0, 3.0), rng.uniform(-3.0, 3.0)];
        let (mut m1, mut v1, mut m2, mut v2) = ([0.0], [0.0], [0.0], [0.0]);
        sogp.predict(&t, &mut m1, &mut v1).unwrap();
        gpr.predict(&t, &mut m2, &mut v2).unwrap();
        assert!((m1[0] - m2[0]).abs() < 1e-10 && (v1[0] - v2[0]).abs() < 1e-10);
    }
}

#[test]
fn full_step_then_deleting_it_equals_projected_step() {
    let mut rng = Rng::new(3);
    let mut base = SparseOnlineGp::new(hp2(), settings(20, 1e-6));
    for _ in 0..12 {
        let x = [rng.uniform(-2.0, 2.0), rng.uniform(-2.0, 2.0)];
        base.update(&x, f2(&x));
    }
    for trial in 0..5 {
        let x = [rng.uniform(-2.0, 2.0), rng.uniform(-2.0, 2.0)];
        let y = f2(&x) + 0.3;
        let mut a = base.clone();
        assert_eq!(a.update_forced(&x, y, StepKind::Full), StepKind::Full);
        a.delete(a.len() - 1);
        let mut b = base.clone();
        assert_eq!(
            b.update_forced(&x, y, StepKind::Projected),
            StepKind::Projected
        );
        let scale = |v: &[f64]| v.iter().fold(1.0f64, |m, x| m.max(x.abs()));
        assert!(
            max_diff(a.alpha(), b.alpha()) < 1e-12 * scale(b.alpha()),
            "trial {trial}"
        );
        assert!(max_diff(&a.c_matrix(), &b.c_matrix()) < 1e-12 * scale(&b.c_matrix()));
        assert!(max_diff(&a.q_matrix(), &b.q_matrix()) < 1e-12 * scale(&b.q_matrix()));
    }
}

#[test]
fn eta_one_differs_from_eta_scaled() {
    let mut rng = Rng::new(4);
    let mk = |eta: bool| {
        let mut s = settings(20, 1e-6);
        s.eta_scaling = eta;
        SparseOnlineGp::new(hp2(), s)
    };
    let (mut a, mut b) = (mk(true), mk(false));
    let pts: Vec<[f64; 2]> = (0..12)
        .map(|_| [rng.uniform(-2.0, 2.0), rng.uniform(-2.0, 2.0)])
        .collect();
    for p in &pts {
        a.update(p, f2(p));
        b.update(p, f2(p));
    }
    let x = [0.1, 0.2];
    a.update_forced(&x, 1.0, StepKind::Projected);
    b.update_forced(&x, 1.0, StepKind::Projected);
    assert!(max_diff(a.alpha(), b.alpha()) > 1e-9);
}

/// `K_B^{-1}` computed directly from the basis vectors.
fn kb_inverse(gp: &SparseOnlineGp) -> Vec<f64> {
    let n = gp.len();
    let d = gp.hyperparameters().n_in;
    let k = gp.hyperparameters().kernel();
    let bv = gp.basis_vectors();
    let m = nalgebra::DMatrix::from_fn(n, n, |i, j| {
        k.eval(&bv[i * d..(i + 1) * d], &bv[j * d..(j + 1) * d])
    });
    m.try_inverse().unwrap().as_slice().to_vec()
}

#[test]
fn deletion_keeps_q_the_inverse_of_kb() {
    let mut rng = Rng::new(5);
    let mut gp = SparseOnlineGp::new(hp2(), settings(10, 0.05));
    for i in 0..300 {
        // Mostly spread-out points (full steps and deletions), some in a small cluster
        // (projected steps).
        let r = if i % 3 == 0 { 0.05 } else { 3.0 };
        let x = [rng.uniform(-r, r), rng.uniform(-r, r)];
        gp.update(&x, f2(&x) + 0.1 * rng.normal());
    }
    assert_eq!(gp.len(), 10);
    assert!(
        gp.counters().deletions > 0 && gp.counters().projected_steps > 0,
        "{:?}",
        gp.counters()
    );
    let q = gp.q_matrix();
    let inv = kb_inverse(&gp);
    let scale = inv.iter().fold(1.0f64, |m, x| m.max(x.abs()));
    assert!(
        max_diff(&q, &inv) < 1e-8 * scale,
        "{}",
        max_diff(&q, &inv) / scale
    );
    // C and Q stay exactly symmetric.
    let c = gp.c_matrix();
    let n = gp.len();
    for i in 0..n {
        for j in 0..n {
            assert_eq!(c[i + j * n], c[j + i * n]);
            assert_eq!(q[i + j * n], q[j + i * n]);
        }
    }
    gp.rebuild_q();
    assert!(max_diff(&gp.q_matrix(), &inv) < 1e-6 * scale);
}

#[test]
fn variances_stay_non_negative_and_finite_over_1e5_updates() {
    let cfg = GpConfig {
        capacity: Some(10),
        lengthscales: Some(vec![0.3, 2.0]),
        signal_variance: Some(4.0),
        noise_variance: Some(1e-4),
        noise_floor: 0.0,
        optimise: false,
        rebuild_every: 1000,
        ..GpConfig::default()
    };
    let mut gp = Sogp::new(cfg, 2, 1).unwrap();
    let mut rng = Rng::new(6);
    let (mut m, mut v) = ([0.0], [0.0]);
    for i in 0..100_000u32 {
        // Clusters, exact repeats and occasional far-away points.
        let x = match i % 7 {
            0 => [0.5, 0.5],
            1 => [rng.uniform(-0.01, 0.01), 1.0],
            6 => [rng.uniform(-50.0, 50.0), rng.uniform(-50.0, 50.0)],
            _ => [rng.uniform(-2.0, 2.0), rng.uniform(-2.0, 2.0)],
        };
        gp.update(&x, &[f2(&x) + 0.01 * rng.normal()]).unwrap();
        if i % 10 == 0 {
            let t = [rng.uniform(-3.0, 3.0), rng.uniform(-3.0, 3.0)];
            gp.predict(&t, &mut m, &mut v).unwrap();
            assert!(
                m[0].is_finite() && v[0].is_finite() && v[0] >= 0.0,
                "update {i}: {m:?} {v:?}"
            );
            gp.predict(&x, &mut m, &mut v).unwrap();
            assert!(
                m[0].is_finite() && v[0].is_finite() && v[0] >= 0.0,
                "update {i}"
            );
        }
    }
    let st = gp.stats();
    assert_eq!(st.outputs[0].basis_vectors, 10);
    assert!(st.outputs[0].counters.q_rebuilds >= 99);
}

#[test]
fn bad_input_is_rejected_and_leaves_the_model_unchanged() {
    let cfg = GpConfig {
        capacity: Some(8),
        ..GpConfig::default()
    };
    let nan_prior: invdyn_sogp::SharedPrior = Arc::new(|x: &[f64], m: &mut [f64]| {
        m[0] = if x[0] > 10.0 { f64::NAN } else { 0.0 };
        m[1] = 0.0;
    });
    let mut gp = Sogp::new(cfg, 2, 2).unwrap().with_prior(nan_prior);
    let mut rng = Rng::new(7);
    for _ in 0..30 {
        let x = [rng.uniform(-1.0, 1.0), rng.uniform(-1.0, 1.0)];
        gp.update(&x, &[f2(&x), -f2(&x)]).unwrap();
        gp.learn_step();
    }
    let before = gp.to_json().unwrap();
    assert!(gp.update(&[f64::NAN, 0.0], &[0.0, 0.0]).is_err());
    assert!(gp.update(&[0.0, f64::INFINITY], &[0.0, 0.0]).is_err());
    assert!(gp.update(&[0.0, 0.0], &[f64::NAN, 0.0]).is_err());
    assert!(gp.update(&[0.0], &[0.0, 0.0]).is_err());
    assert!(gp.update(&[0.0, 0.0], &[0.0]).is_err());
    assert!(
        gp.update(&[11.0, 0.0], &[0.0, 0.0]).is_err(),
        "non-finite prior"
    );
    assert!(
        gp.update_with_prior(&[0.0, 0.0], &[0.0, 0.0], &[1.0])
            .is_err()
    );
    let (mut m, mut v) = ([0.0; 2], [0.0; 2]);
    assert!(gp.predict(&[0.0, f64::NAN], &mut m, &mut v).is_err());
    assert!(gp.predict(&[0.0, 0.0], &mut m[..1], &mut v).is_err());
    assert_eq!(gp.to_json().unwrap(), before);
    let err = gp.update(&[0.0], &[0.0, 0.0]).unwrap_err().to_string();
    assert!(err.contains("`x`") && err.contains("expected 2"), "{err}");
}

#[test]
fn with_a_prior_and_no_data_the_prior_is_predicted_exactly() {
    let prior: invdyn_sogp::SharedPrior = Arc::new(|x: &[f64], m: &mut [f64]| {
        m[0] = 3.0 * x[0].sin() + x[1];
        m[1] = -1.25;
    });
    let cfg = GpConfig {
        signal_variance: Some(2.0),
        norm_out: Some(vec![1.0, 3.0]),
        ..GpConfig::default()
    };
    let sogp = Sogp::new(cfg.clone(), 2, 2)
        .unwrap()
        .with_prior(prior.clone());
    let gpr = Gpr::new(cfg, 2, 2).unwrap().with_prior(prior.clone());
    let x = [0.7, -0.2];
    let mut expect = [0.0; 2];
    prior.mean(&x, &mut expect);
    let (mut m, mut v) = ([0.0; 2], [0.0; 2]);
    sogp.predict(&x, &mut m, &mut v).unwrap();
    assert_eq!((m, v), (expect, [2.0, 18.0]));
    gpr.predict(&x, &mut m, &mut v).unwrap();
    assert_eq!((m, v), (expect, [2.0, 18.0]));
}

#[test]
fn prior_mean_beats_zero_mean_far_from_the_data() {
    // True function = prior + a small correction; data only in [-1, 1]^2.
    let prior_f = |x: &[f64]| 2.0 * x[0].sin() + 0.5 * x[1] * x[1];
    let truth = move |x: &[f64]| prior_f(x) + 0.2 * (2.0 * x[1]).cos();
    let cfg = GpConfig {
        capacity: Some(25),
        optimise: false,
        ..GpConfig::default()
    };
    let mut rng = Rng::new(8);
    let x = uniform_points(&mut rng, 400, 2, -1.0, 1.0);
    let y = targets(&mut rng, &x, 0.05, truth);
    let prior: invdyn_sogp::SharedPrior =
        Arc::new(move |x: &[f64], m: &mut [f64]| m[0] = prior_f(x));
    let mut with = Sogp::new(cfg.clone(), 2, 1).unwrap().with_prior(prior);
    let mut without = Sogp::new(cfg, 2, 1).unwrap();
    with.fit(&x, &y).unwrap();
    without.fit(&x, &y).unwrap();
    let (mut e_with, mut e_without) = (0.0, 0.0);
    let mut m = [0.0];
    for _ in 0..200 {
        let t = [rng.uniform(2.0, 3.0), rng.uniform(-3.0, -2.0)];
        with.predict_mean(&t, &mut m).unwrap();
        e_with += (m[0] - truth(&t)).powi(2);
        without.predict_mean(&t, &mut m).unwrap();
        e_without += (m[0] - truth(&t)).powi(2);
    }
    assert!(
        e_with < 0.1 * e_without,
        "with prior {e_with}, without {e_without}"
    );
}

#[test]
fn saved_models_predict_identically_and_resume_learning() {
    let cfg = GpConfig {
        capacity: Some(12),
        window: Some(20),
        ..GpConfig::default()
    };
    let mut a = Sogp::new(cfg, 2, 1).unwrap();
    let mut rng = Rng::new(9);
    for _ in 0..60 {
        let x = [rng.uniform(-2.0, 2.0), rng.uniform(-2.0, 2.0)];
        a.update(&x, &[f2(&x)]).unwrap();
        a.learn_step();
    }
    let dir = std::env::temp_dir().join(format!("invdyn-sogp-test-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("sogp.json");
    a.save(&path).unwrap();
    let mut b = Sogp::load(&path).unwrap();
    std::fs::remove_file(&path).ok();
    for _ in 0..40 {
        let x = [rng.uniform(-2.0, 2.0), rng.uniform(-2.0, 2.0)];
        let (mut ma, mut va, mut mb, mut vb) = ([0.0], [0.0], [0.0], [0.0]);
        a.predict(&x, &mut ma, &mut va).unwrap();
        b.predict(&x, &mut mb, &mut vb).unwrap();
        assert_eq!((ma, va), (mb, vb));
        a.update(&x, &[f2(&x)]).unwrap();
        b.update(&x, &[f2(&x)]).unwrap();
        assert_eq!(a.learn_step(), b.learn_step());
    }
    assert_eq!(a.to_json().unwrap(), b.to_json().unwrap());
}

#[test]
fn swap_with_bv_data_only_is_the_exact_gp_on_the_bvs() {
    let mut rng = Rng::new(10);
    let mut s = settings(15, 1e-6);
    s.jitter = 0.0; // exact comparison
    let mut gp = SparseOnlineGp::new(hp2(), s);
    for _ in 0..100 {
        let x = [rng.uniform(-2.0, 2.0), rng.uniform(-2.0, 2.0)];
        gp.update(&x, f2(&x) + 0.1 * rng.normal());
    }
    let new_hp = Hyperparameters::new(KernelKind::SeArd, 2, &[0.9, 0.8], 1.0, 0.02, 0.0).unwrap();
    let bv = gp.basis_vectors().to_vec();
    let n = gp.len();
    // Targets at the BVs: rebuild with data = the BVs themselves.
    let ys: Vec<f64> = (0..n).map(|i| f2(&bv[2 * i..2 * i + 2])).collect();
    assert!(gp.rebuild_with(&new_hp, &bv, &ys, n));
    assert_eq!(gp.len(), n);
    let mut exact = ExactGp::new(new_hp, n);
    exact.set_data(&bv, &ys).unwrap();
    assert!(
        max_diff(gp.alpha(), exact.alpha()) < 1e-8,
        "{} {:?} {:?}",
        max_diff(gp.alpha(), exact.alpha()),
        gp.alpha(),
        exact.alpha()
    );
    let neg: Vec<f64> = exact.precision().iter().map(|v| -v).collect();
    let scale = neg.iter().fold(1.0f64, |m, x| m.max(x.abs()));
    assert!(max_diff(&gp.c_matrix(), &neg) < 1e-8 * scale);
    let inv = kb_inverse(&gp);
    let scale = inv.iter().fold(1.0f64, |m, x| m.max(x.abs()));
    assert!(max_diff(&gp.q_matrix(), &inv) < 1e-6 * scale);
}

#[test]
fn models_are_send_and_sync() {
    fn check<T: Send + Sync>() {}
    check::<Sogp>();
    check::<Gpr>();
    check::<invdyn_sogp::Spgp>();
}

/// The periodic rebuilds of `Q` (`O(M^3)` each) of a multi-output SOGP are spread over
/// the period: no single update rebuilds every output.
#[test]
fn outputs_rebuild_q_in_different_updates() {
    let mut rng = Rng::new(8);
    let cfg = GpConfig {
        capacity: Some(10),
        rebuild_every: 60,
        optimise: false,
        ..GpConfig::default()
    };
    let mut gp = invdyn_sogp::Sogp::new(cfg, 2, 3).unwrap();
    let mut seen = std::collections::BTreeSet::new();
    for i in 0..240 {
        let x = [rng.uniform(-2.0, 2.0), rng.uniform(-2.0, 2.0)];
        let before: Vec<u64> = (0..3).map(|j| gp.output(j).counters().q_rebuilds).collect();
        gp.update(&x, &[x[0].sin(), x[1].cos(), x[0] * x[1]])
            .unwrap();
        let rebuilt: Vec<usize> = (0..3)
            .filter(|&j| gp.output(j).counters().q_rebuilds > before[j])
            .collect();
        assert!(rebuilt.len() <= 1, "update {i} rebuilt outputs {rebuilt:?}");
        seen.extend(rebuilt);
    }
    assert_eq!(seen.len(), 3, "every output rebuilt at some point");
}
