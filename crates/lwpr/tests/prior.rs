//! Prior knowledge (thesis 5.2, Algorithm 4): with a prior and no data the model
//! predicts the prior's first-order expansion around the query; the slope comes from the
//! prior analytically or by perturbation (5.2); training points create RFs from the
//! prior, which then learn the residual; a failing prior falls back to plain creation.

mod common;

use common::Rng;
use invdyn_lwpr::{Lwpr, LwprConfig, MatrixSpec, NormSpec, Prior};

/// tau(x) = [sin(x0) + x1^2, cos(x1) - 0.5 x0 x1], with its Jacobian.
struct Analytic;

fn tau(x: &[f64], y: &mut [f64]) {
    y[0] = x[0].sin() + x[1] * x[1];
    y[1] = x[1].cos() - 0.5 * x[0] * x[1];
}

impl Prior for Analytic {
    fn value(&self, x: &[f64], y: &mut [f64]) {
        tau(x, y)
    }
    fn slope(&self, x: &[f64], jac: &mut [f64]) -> bool {
        jac[0] = x[0].cos();
        jac[1] = 2.0 * x[1];
        jac[2] = -0.5 * x[1];
        jac[3] = -x[1].sin() - 0.5 * x[0];
        true
    }
}

fn jac_of_tau(x: &[f64]) -> [f64; 4] {
    let mut j = [0.0; 4];
    Analytic.slope(x, &mut j);
    j
}

fn config() -> LwprConfig {
    LwprConfig {
        norm_in: NormSpec::List(vec![2.0, 0.5]),
        norm_out: NormSpec::List(vec![3.0, 1.5]),
        init_d: MatrixSpec::Scalar(10.0),
        ..LwprConfig::default()
    }
}

/// With no data, a query at x* creates one RF per output holding the expansion
/// tau(x*) + J (x - x*), which is then the prediction near x*.
fn check_first_order(mut model: Lwpr, tol: f64) {
    let xs = [0.3, -0.4];
    let mut y = [0.0; 2];
    assert_eq!(model.query(&xs, &mut y).unwrap(), 2);
    let mut t = [0.0; 2];
    tau(&xs, &mut t);
    assert!(
        (y[0] - t[0]).abs() < 1e-12 && (y[1] - t[1]).abs() < 1e-12,
        "{y:?} {t:?}"
    );
    let j = jac_of_tau(&xs);
    let mut jac = [0.0; 4];
    for d in [[0.01, 0.0], [0.0, -0.02], [0.03, 0.02]] {
        let x = [xs[0] + d[0], xs[1] + d[1]];
        model.predict_jacobian(&x, &mut y, &mut jac).unwrap();
        for i in 0..2 {
            let lin = t[i] + j[2 * i] * d[0] + j[2 * i + 1] * d[1];
            assert!(
                (y[i] - lin).abs() < tol,
                "output {i}: {} vs expansion {lin}",
                y[i]
            );
        }
    }
    // the Jacobian of a single linear RF away from its centre includes the weight term,
    // at the centre it is exactly the prior's slope
    model.predict_jacobian(&xs, &mut y, &mut jac).unwrap();
    for (a, b) in jac.iter().zip(&j) {
        assert!((a - b).abs() < 100.0 * tol, "{jac:?} vs {j:?}");
    }
    // a second query at the same point creates nothing
    assert_eq!(model.query(&xs, &mut y).unwrap(), 0);
    let s = model.stats();
    for o in &s.outputs {
        assert_eq!((o.rfs, o.created_from_prior, o.created_at_query), (1, 1, 1));
    }
}

#[test]
fn no_data_predicts_the_first_order_expansion_analytic_slope() {
    let model = Lwpr::new(config(), 2, 2).unwrap().with_prior(Analytic);
    check_first_order(model, 1e-12);
}

#[test]
fn no_data_predicts_the_first_order_expansion_perturbation_slope() {
    let model = Lwpr::new(config(), 2, 2).unwrap().with_prior(tau);
    check_first_order(model, 1e-6);
}

#[test]
fn uncovered_outputs_predict_the_prior_value() {
    let mut model = Lwpr::new(config(), 2, 2).unwrap();
    let mut y = [1.0; 2];
    model.predict(&[0.2, 0.1], &mut y).unwrap();
    assert_eq!(y, [0.0, 0.0], "no prior, no data: zero");
    model.set_prior(Analytic);
    let mut t = [0.0; 2];
    tau(&[0.2, 0.1], &mut t);
    model.predict(&[0.2, 0.1], &mut y).unwrap();
    assert_eq!(y, t);
    let (mut c, mut w) = ([0.0; 2], [0.0; 2]);
    model
        .predict_with_confidence(&[0.2, 0.1], &mut y, &mut c, &mut w)
        .unwrap();
    assert_eq!(y, t);
    assert!(c.iter().all(|c| c.is_infinite()));
    let mut jac = [0.0; 4];
    model
        .predict_jacobian(&[0.2, 0.1], &mut y, &mut jac)
        .unwrap();
    assert_eq!(jac, jac_of_tau(&[0.2, 0.1]));
    // nothing was created by predicting
    assert_eq!(model.total_rfs(), 0);
    // a query far from the first creates a second RF per output
    model.query(&[0.2, 0.1], &mut y).unwrap();
    model.query(&[-3.0, 2.0], &mut y).unwrap();
    assert_eq!(model.rfs_per_output(), vec![2, 2]);
}

/// The truth differs from the prior by a smooth residual; training with the prior is
/// better early on and keeps learning the residual.
fn truth(x: &[f64], y: &mut [f64]) {
    tau(x, y);
    y[0] += 0.3 * (2.0 * x[1]).sin();
    y[1] += 0.2 * x[0];
}

fn error_after(model: &mut Lwpr, n: usize, seed: u64) -> f64 {
    let mut rng = Rng::new(seed);
    let mut y = [0.0; 2];
    for _ in 0..n {
        let x = [rng.range(-1.0, 1.0), rng.range(-1.0, 1.0)];
        truth(&x, &mut y);
        model.update(&x, &y).unwrap();
    }
    let (mut se, mut p, mut t) = (0.0, [0.0; 2], [0.0; 2]);
    let mut count = 0;
    for i in 0..21 {
        for j in 0..21 {
            let x = [-0.9 + 0.09 * i as f64, -0.9 + 0.09 * j as f64];
            model.predict(&x, &mut p).unwrap();
            truth(&x, &mut t);
            se += (p[0] - t[0]).powi(2) + (p[1] - t[1]).powi(2);
            count += 2;
        }
    }
    (se / count as f64).sqrt()
}

#[test]
fn training_points_create_rfs_from_the_prior() {
    let mut with = Lwpr::new(config(), 2, 2).unwrap().with_prior(Analytic);
    let mut without = Lwpr::new(config(), 2, 2).unwrap();
    let prior_only = error_after(&mut with.clone(), 0, 1);
    let e_with = error_after(&mut with, 10, 1);
    let e_without = error_after(&mut without, 10, 1);
    eprintln!(
        "RMS: prior alone {prior_only:.4}; after 10 samples with prior {e_with:.4}, without {e_without:.4}"
    );
    assert!(e_with < 0.3 * e_without, "{e_with} vs {e_without}");
    assert!(e_with < 1.2 * prior_only, "{e_with} vs {prior_only}");
    let s = with.stats();
    for o in &s.outputs {
        assert!(o.created > 0);
        assert_eq!(o.created, o.created_from_prior);
        assert_eq!(o.created_at_query, 0);
    }
    // learning continues: the residual between prior and truth is learned
    let e_with = error_after(&mut with, 3000, 2);
    let e_without = error_after(&mut without, 3000, 2);
    eprintln!("RMS after 3010 samples: with prior {e_with:.4}, without {e_without:.4}");
    assert!(e_with < 0.3 * prior_only, "{e_with} vs {prior_only}");
    assert!(e_with < 1.5 * e_without, "{e_with} vs {e_without}");
}

#[test]
fn perturbation_and_analytic_slopes_agree() {
    let mut a = Lwpr::new(config(), 2, 2).unwrap().with_prior(Analytic);
    let mut b = Lwpr::new(config(), 2, 2).unwrap().with_prior(tau);
    let mut y = [0.0; 2];
    a.query(&[0.7, 0.2], &mut y).unwrap();
    b.query(&[0.7, 0.2], &mut y).unwrap();
    for dim in 0..2 {
        let (ra, rb) = (
            a.receptive_field(dim, 0).unwrap(),
            b.receptive_field(dim, 0).unwrap(),
        );
        for (sa, sb) in ra.slope().iter().zip(rb.slope()) {
            assert!((sa - sb).abs() < 1e-4, "{sa} vs {sb}");
        }
        assert!(ra.trustworthy());
        assert_eq!(ra.beta0(), rb.beta0());
    }
}

#[test]
fn a_failing_prior_falls_back_to_plain_creation() {
    let mut model = Lwpr::new(config(), 2, 2)
        .unwrap()
        .with_prior(|_x: &[f64], y: &mut [f64]| y.fill(f64::NAN));
    let mut y = [0.0; 2];
    model.update(&[0.1, 0.2], &[1.0, 2.0]).unwrap();
    let before = model.to_json().unwrap();
    // nothing covers the query point and the prior is NaN there: the prediction would be
    // NaN, so the query is an error (no silent NaN) and leaves the model unchanged
    assert!(matches!(
        model.query(&[5.0, 5.0], &mut y),
        Err(invdyn_lwpr::LwprError::NonFiniteResult { name: "y", .. })
    ));
    assert_eq!(model.to_json().unwrap(), before);
    let s = model.stats();
    for o in &s.outputs {
        assert_eq!((o.created, o.created_from_prior), (1, 0));
        assert_eq!(o.prior_failures, 1, "{o:?}");
    }
    let rf = model.receptive_field(1, 0).unwrap();
    assert_eq!(rf.beta0(), 2.0 / 1.5);
}
