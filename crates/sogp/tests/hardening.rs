//! Issue 14 for the GP learners: sizes are checked against documented limits before
//! anything is allocated, every number of the configuration is range-checked, `update`
//! is transactional (refused samples leave the model bit-identical), the outlier gate,
//! non-finite predictions and `fit` rows are errors naming what is wrong.

mod common;

use std::sync::Arc;

use common::{Rng, f2};
use invdyn_sogp::{
    ExactGp, GpConfig, GpError, Gpr, Hyperparameters, KernelKind, SharedPrior, Sogp, SogpSettings,
    SparseOnlineGp, Spgp,
};
use nalgebra::DMatrix;
use serde_json::Value;

/// The three learners behind one interface.
#[derive(Clone, Copy, Debug)]
enum Kind {
    Sogp,
    Spgp,
    Gpr,
}

const KINDS: [Kind; 3] = [Kind::Sogp, Kind::Spgp, Kind::Gpr];

enum Any {
    Sogp(Sogp),
    Spgp(Spgp),
    Gpr(Gpr),
}

impl Any {
    fn new(kind: Kind, cfg: GpConfig, n_in: usize, n_out: usize) -> Result<Self, GpError> {
        Ok(match kind {
            Kind::Sogp => Any::Sogp(Sogp::new(cfg, n_in, n_out)?),
            Kind::Spgp => Any::Spgp(Spgp::new(cfg, n_in, n_out)?),
            Kind::Gpr => Any::Gpr(Gpr::new(cfg, n_in, n_out)?),
        })
    }
    fn update(&mut self, x: &[f64], y: &[f64]) -> Result<(), GpError> {
        match self {
            Any::Sogp(m) => m.update(x, y),
            Any::Spgp(m) => m.update(x, y),
            Any::Gpr(m) => m.update(x, y),
        }
    }
    fn fit(&mut self, x: &DMatrix<f64>, y: &DMatrix<f64>) -> Result<(), GpError> {
        match self {
            Any::Sogp(m) => m.fit(x, y).map(|_| ()),
            Any::Spgp(m) => m.fit(x, y).map(|_| ()),
            Any::Gpr(m) => m.fit(x, y).map(|_| ()),
        }
    }
    fn predict(&self, x: &[f64], mean: &mut [f64], var: &mut [f64]) -> Result<(), GpError> {
        match self {
            Any::Sogp(m) => m.predict(x, mean, var),
            Any::Spgp(m) => m.predict(x, mean, var),
            Any::Gpr(m) => m.predict(x, mean, var),
        }
    }
    fn learn(&mut self) {
        match self {
            Any::Sogp(m) => {
                m.learn_step();
            }
            Any::Spgp(m) => {
                m.learn_step();
            }
            Any::Gpr(_) => {}
        }
    }
    fn json(&self) -> String {
        match self {
            Any::Sogp(m) => m.to_json(),
            Any::Spgp(m) => m.to_json(),
            Any::Gpr(m) => m.to_json(),
        }
        .unwrap()
    }
    fn outliers(&self) -> u64 {
        match self {
            Any::Sogp(m) => m.stats().outliers,
            Any::Spgp(m) => m.stats().outliers,
            Any::Gpr(m) => m.stats().outliers,
        }
    }
    fn set_prior(&mut self, p: SharedPrior) {
        match self {
            Any::Sogp(m) => m.set_prior(Some(p)),
            Any::Spgp(m) => m.set_prior(Some(p)),
            Any::Gpr(m) => m.set_prior(Some(p)),
        }
    }
}

fn small(kind: Kind) -> GpConfig {
    GpConfig {
        capacity: Some(match kind {
            Kind::Gpr => 200,
            _ => 8,
        }),
        window: Some(30),
        max_iterations: 5,
        ..GpConfig::default()
    }
}

fn sample(rng: &mut Rng) -> ([f64; 2], [f64; 2]) {
    let x = [rng.uniform(-2.0, 2.0), rng.uniform(-2.0, 2.0)];
    (x, [f2(&x), 1.0 - f2(&x)])
}

/// A model of `kind` trained on 60 samples (a batch fit of 30, then 30 updates).
fn trained(kind: Kind, cfg: GpConfig) -> Any {
    let mut m = Any::new(kind, cfg, 2, 2).unwrap();
    let mut rng = Rng::new(5);
    let x = DMatrix::from_fn(30, 2, |_, _| rng.uniform(-2.0, 2.0));
    let y = DMatrix::from_fn(30, 2, |i, j| {
        let v = f2(&[x[(i, 0)], x[(i, 1)]]);
        if j == 0 { v } else { 1.0 - v }
    });
    m.fit(&x, &y).unwrap();
    for i in 0..30 {
        let (x, y) = sample(&mut rng);
        m.update(&x, &y).unwrap();
        if i % 3 == 0 {
            m.learn();
        }
    }
    m
}

fn config_error(r: Result<Any, GpError>) -> (&'static str, String) {
    match r {
        Err(GpError::InvalidConfig { field, reason }) => (field, reason),
        Err(e) => panic!("unexpected error {e}"),
        Ok(_) => panic!("accepted"),
    }
}

#[test]
fn sizes_above_their_limits_are_refused_before_allocation() {
    for kind in KINDS {
        // The reproducers: u64::MAX capacity / window (a capacity overflow or an
        // index out of bounds at online.rs:324), from TOML as from code.
        let cfg = GpConfig::from_toml_str("capacity = 18446744073709551615").unwrap();
        let (field, reason) = config_error(Any::new(kind, cfg, 3, 2));
        assert_eq!(field, "capacity", "{kind:?}");
        assert!(
            reason.contains("18446744073709551615") && reason.contains("MAX_CAPACITY = 100000"),
            "{reason}"
        );
        let cfg = GpConfig::from_toml_str("window = 9223372036854775807").unwrap();
        let (field, reason) = config_error(Any::new(kind, cfg, 3, 2));
        assert_eq!(field, "window", "{kind:?}");
        assert!(reason.contains("MAX_WINDOW = 1000000"), "{reason}");
        // capacity = 100000 (an 80 GB allocation per output for an exact GP, and worse
        // for the others): within MAX_CAPACITY but over the memory budget.
        let cfg = GpConfig {
            capacity: Some(100_000),
            ..GpConfig::default()
        };
        let (field, reason) = config_error(Any::new(kind, cfg, 3, 2));
        assert_eq!(field, "capacity", "{kind:?}");
        assert!(
            reason.contains("capacity = 100000")
                && reason.contains("MAX_MODEL_BYTES = 4.0 GiB (4294967296 bytes)"),
            "{reason}"
        );
        // Python's `Sogp(3, 2, 10**9)`.
        let cfg = GpConfig {
            capacity: Some(1_000_000_000),
            ..GpConfig::default()
        };
        assert_eq!(config_error(Any::new(kind, cfg, 3, 2)).0, "capacity");
        // A window that alone exceeds the budget is named.
        if !matches!(kind, Kind::Gpr) {
            let cfg = GpConfig {
                window: Some(1_000_000),
                ..GpConfig::default()
            };
            let (field, reason) = config_error(Any::new(kind, cfg, 21, 7));
            assert_eq!(field, "window", "{kind:?}: {reason}");
        }
        // Dimensions.
        for (n_in, n_out, field) in [
            (0, 1, "n_in"),
            (1, 0, "n_out"),
            (1025, 1, "n_in"),
            (1, 1025, "n_out"),
            (usize::MAX, 1, "n_in"),
        ] {
            let (f, reason) = config_error(Any::new(kind, GpConfig::default(), n_in, n_out));
            assert_eq!(f, field, "{kind:?} {n_in} {n_out}: {reason}");
        }
        // The defaults and a realistic arm model are within the limits.
        assert!(
            Any::new(kind, GpConfig::default(), 21, 7).is_ok(),
            "{kind:?}"
        );
    }
}

#[test]
fn an_exact_gp_batch_over_the_memory_budget_is_refused_naming_the_rows() {
    // Without a configured capacity the batch sets it: 20,000 points of two outputs
    // need 6.4 GB of Cholesky factors.
    let mut gpr = Gpr::new(GpConfig::default(), 1, 2).unwrap();
    let x = DMatrix::from_fn(20_000, 1, |i, _| i as f64 * 1e-3);
    let y = DMatrix::from_fn(20_000, 2, |i, _| (i as f64 * 1e-3).sin());
    let before = gpr.to_json().unwrap();
    match gpr.fit(&x, &y) {
        Err(GpError::InvalidData(msg)) => {
            assert!(
                msg.contains("20000 rows") && msg.contains("MAX_MODEL_BYTES"),
                "{msg}"
            );
        }
        other => panic!("{other:?}"),
    }
    assert_eq!(gpr.to_json().unwrap(), before);
    // 400 rows with capacity = 100000 never gets as far as `fit`: `new` refuses it.
    let cfg = GpConfig::from_toml_str("capacity = 100000").unwrap();
    assert!(Gpr::new(cfg, 3, 2).is_err());
}

#[test]
fn every_number_of_the_configuration_is_range_checked() {
    type Edit = fn(&mut GpConfig, f64);
    let cases: &[(&str, Edit, &[f64])] = &[
        (
            "lengthscales",
            |c, v| c.lengthscales = Some(vec![1.0, v]),
            &[0.0, -1.0, f64::NAN, f64::INFINITY, 1e-320, 1e300],
        ),
        (
            "signal_variance",
            |c, v| c.signal_variance = Some(v),
            &[0.0, -1.0, f64::NAN, f64::INFINITY, 1e-320, 1e300],
        ),
        (
            "noise_variance",
            |c, v| c.noise_variance = Some(v),
            &[0.0, -1.0, f64::NAN, f64::NEG_INFINITY, 1e-320, 1e300],
        ),
        (
            "noise_floor",
            |c, v| c.noise_floor = v,
            &[-1e-9, f64::NAN, f64::INFINITY, 1e300],
        ),
        (
            "tolerance",
            |c, v| c.tolerance = v,
            &[-1.0, f64::NAN, f64::INFINITY],
        ),
        ("novelty", |c, v| c.novelty = v, &[-1e-3, 1.5, f64::NAN]),
        ("jitter", |c, v| c.jitter = Some(v), &[-1e-9, 2.0, f64::NAN]),
        (
            "norm_in",
            |c, v| c.norm_in = Some(vec![v]),
            &[0.0, -1.0, 1e-320, f64::NAN, f64::INFINITY, 1e300],
        ),
        (
            "norm_out",
            |c, v| c.norm_out = Some(vec![1.0, v]),
            &[0.0, -1.0, 1e-320, f64::NAN, f64::INFINITY, 1e300],
        ),
        (
            "restart_growth",
            |c, v| c.restart_growth = v,
            &[1.0, -2.0, f64::NAN, f64::INFINITY],
        ),
        (
            "outlier_gate",
            |c, v| c.outlier_gate = Some(v),
            &[0.0, -3.0, f64::NAN, f64::INFINITY],
        ),
        (
            "hyper_trust",
            |c, v| c.hyper_trust = Some(v),
            &[0.0, -1.0, 30.5, f64::NAN, f64::INFINITY],
        ),
        (
            "max_iterations",
            |c, v| c.max_iterations = v as usize,
            &[1e5, 1e19],
        ),
        (
            "line_search_iterations",
            |c, v| c.line_search_iterations = v as usize,
            &[1e4, 1e19],
        ),
    ];
    for (key, edit, bad) in cases {
        for &v in *bad {
            let mut cfg = GpConfig::default();
            edit(&mut cfg, v);
            match cfg.validate() {
                Err(GpError::InvalidConfig { field, reason }) => {
                    assert_eq!(field, *key, "{key} = {v}: {reason}");
                }
                other => panic!("{key} = {v}: {other:?}"),
            }
            for kind in KINDS {
                assert_eq!(config_error(Any::new(kind, cfg.clone(), 2, 2)).0, *key);
            }
        }
    }
    // The norm_out = 1e-320, from TOML: refused with the key, value and range.
    let cfg = GpConfig::from_toml_str("norm_out = [1e-320]").unwrap();
    let msg = cfg.validate().unwrap_err().to_string();
    assert!(
        msg.contains("norm_out") && msg.contains("MIN_NORM"),
        "{msg}"
    );
    // Values at the ends of the ranges are accepted.
    let cfg = GpConfig {
        lengthscales: Some(vec![1e-100, 1e100]),
        signal_variance: Some(1e100),
        noise_variance: Some(1e-100),
        noise_floor: 0.0,
        novelty: 1.0,
        jitter: Some(1.0),
        norm_in: Some(vec![1e-100, 1e100]),
        norm_out: Some(vec![1e100]),
        outlier_gate: Some(1e-3),
        max_iterations: 10_000,
        ..GpConfig::default()
    };
    assert!(cfg.validate().is_ok());
}

#[test]
fn refused_samples_leave_every_model_bit_identical() {
    let nan_prior: SharedPrior = Arc::new(|x: &[f64], m: &mut [f64]| {
        m[0] = if x[0] > 10.0 { f64::NAN } else { 0.0 };
        m[1] = if x[0] < -10.0 { 1e308 } else { 0.0 };
    });
    for kind in KINDS {
        let mut m = trained(kind, small(kind));
        m.set_prior(nan_prior.clone());
        let before = m.json();
        let bad: &[(&[f64], &[f64], &str)] = &[
            (&[f64::NAN, 0.0], &[0.0, 0.0], "not finite"),
            (&[0.0, f64::INFINITY], &[0.0, 0.0], "not finite"),
            (&[0.0, 0.0], &[f64::NAN, 0.0], "not finite"),
            (&[0.0, 0.0], &[0.0, f64::NEG_INFINITY], "not finite"),
            (&[11.0, 0.0], &[0.0, 0.0], "not finite"),
            // The y = [1e200, 1e200], and finite values too large to learn.
            (&[0.0, 0.0], &[1e200, 1e200], "too large"),
            (&[0.0, 0.0], &[0.0, -1e61], "too large"),
            (&[1e61, 0.0], &[0.0, 0.0], "too large"),
            // y - m(x) overflows: (-1e308 - 1e308) is -inf.
            (&[-11.0, 0.0], &[0.0, -1e308], "too large"),
        ];
        for (x, y, why) in bad {
            let e = m.update(x, y).unwrap_err();
            assert!(e.to_string().contains(why), "{kind:?} {x:?} {y:?}: {e}");
            assert!(e.refusal_reason().is_some());
        }
        assert_eq!(m.json(), before, "{kind:?}");
        let e = m
            .update(&[0.0, 0.0], &[1e200, 1e200])
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("`y[0]` = 1e200") && e.contains("MAX_MAGNITUDE") && e.contains("1e60"),
            "{e}"
        );
    }
}

#[test]
fn a_target_of_1e200_no_longer_poisons_the_models() {
    // The issue: one update(x, [1e200, 1e200]) made every later mean ~1e198 and the
    // confidence NaN. Now it is refused, and the model goes on exactly as a twin that
    // never saw it.
    for kind in KINDS {
        let mut a = trained(kind, small(kind));
        let mut b = trained(kind, small(kind));
        assert!(a.update(&[0.5, 0.5], &[1e200, 1e200]).is_err());
        let mut rng = Rng::new(77);
        for _ in 0..20 {
            let (x, y) = sample(&mut rng);
            a.update(&x, &y).unwrap();
            b.update(&x, &y).unwrap();
            a.learn();
            b.learn();
        }
        assert_eq!(a.json(), b.json(), "{kind:?}");
        let (mut mean, mut var) = ([0.0; 2], [0.0; 2]);
        a.predict(&[0.4, 0.3], &mut mean, &mut var).unwrap();
        let truth = f2(&[0.4, 0.3]);
        assert!(
            (mean[0] - truth).abs() < 0.5 && var.iter().all(|v| v.is_finite() && *v >= 0.0),
            "{kind:?}: {mean:?} {var:?}"
        );
    }
}

/// `outputs[j].alpha[0]` of a saved SOGP set to `v`.
fn with_alpha(json: &str, j: usize, v: f64) -> String {
    let mut doc: Value = serde_json::from_str(json).unwrap();
    doc["outputs"][j]["alpha"][0] = Value::from(v);
    doc.to_string()
}

#[test]
fn a_sogp_update_that_would_overflow_is_refused_across_all_outputs() {
    let cfg = GpConfig {
        optimise: false,
        ..small(Kind::Sogp)
    };
    let Any::Sogp(m) = trained(Kind::Sogp, cfg) else {
        unreachable!()
    };
    // Output 1 holds a coefficient near MAX_STATE (a valid model); a sample at that
    // basis vector would push it over. Output 0 alone would accept the sample.
    let json = with_alpha(&m.to_json().unwrap(), 1, 9.9e199);
    let mut m = Sogp::from_json(&json).unwrap();
    let bv = m.output(1).basis_vectors()[..2].to_vec();
    let before = m.to_json().unwrap();
    let mut one = m.clone();
    match m.update(&bv, &[0.0, 0.0]) {
        Err(GpError::NonFiniteUpdate { output, field }) => {
            assert_eq!((output, field), (1, "alpha"));
        }
        other => panic!("{other:?}"),
    }
    assert_eq!(m.to_json().unwrap(), before);
    // The refusal is the update's, not the data's: with a normal output 1 it is taken.
    let fixed = with_alpha(&before, 1, one.output(1).alpha()[1]);
    one = Sogp::from_json(&fixed).unwrap();
    assert!(one.update(&bv, &[0.0, 0.0]).is_ok());
}

#[test]
fn an_exact_gp_point_that_would_overflow_is_refused() {
    let hp = Hyperparameters::new(KernelKind::SeArd, 1, &[1.0], 1.0, 1e-6, 0.0).unwrap();
    let mut gp = ExactGp::new(hp, 10);
    gp.add(&[0.0], 1.0).unwrap();
    gp.add(&[0.5], 2.0).unwrap();
    let alpha = gp.alpha().to_vec();
    // A target of 1e300 on the building block (the models refuse it up front):
    // L^{-1} y is 1e303, above MAX_STATE.
    match gp.add(&[0.01], 1e300) {
        Err(GpError::NonFiniteUpdate { field, .. }) => assert_eq!(field, "z"),
        other => panic!("{other:?}"),
    }
    assert_eq!((gp.len(), gp.alpha()), (2, &alpha[..]));
    assert!(gp.add(&[0.01], 1.5).is_ok());
}

#[test]
fn sogp_building_block_refuses_instead_of_overflowing() {
    let hp = Hyperparameters::new(KernelKind::SeArd, 1, &[1.0], 1.0, 0.1, 0.0).unwrap();
    let settings = SogpSettings {
        capacity: 5,
        novelty: 1e-4,
        eta_scaling: true,
        rebuild_every: 0,
        jitter: 1e-8,
        window: 0,
    };
    let mut gp = SparseOnlineGp::new(hp, settings);
    gp.update(&[0.0], 1.0);
    gp.update(&[1.0], 1.0);
    let alpha = gp.alpha().to_vec();
    // alpha would be ~1e300 / (sn^2 + s^2): refused, unchanged.
    assert_eq!(gp.update(&[0.5], 1e300), invdyn_sogp::StepKind::Refused);
    assert!(gp.try_update(&[0.5], f64::MAX).is_err());
    assert_eq!(gp.alpha(), &alpha[..]);
    assert_eq!(gp.counters().updates, 2);
}

#[test]
fn swaps_never_take_non_finite_hyperparameters() {
    let hp = Hyperparameters::new(KernelKind::SeArd, 2, &[1.0], 1.0, 0.1, 1e-6).unwrap();
    let settings = SogpSettings {
        capacity: 10,
        novelty: 1e-4,
        eta_scaling: true,
        rebuild_every: 0,
        jitter: 1e-8,
        window: 20,
    };
    let mut gp = SparseOnlineGp::new(hp.clone(), settings);
    let mut rng = Rng::new(3);
    for _ in 0..40 {
        let x = [rng.uniform(-2.0, 2.0), rng.uniform(-2.0, 2.0)];
        gp.update(&x, f2(&x));
    }
    let alpha = gp.alpha().to_vec();
    // An infinite noise variance would have been swapped in (1 / sn^2 = 0 keeps the
    // rebuilt posterior finite); NaN and infinite kernels neither.
    for (field, v) in [
        ("noise", 400.0),
        ("signal", 400.0),
        ("signal", f64::NAN),
        ("lengthscale", -400.0),
    ] {
        let mut bad = hp.clone();
        match field {
            "noise" => bad.log_noise_excess = v,
            "signal" => bad.log_signal = v,
            _ => bad.log_lengthscales[1] = v,
        }
        assert!(!gp.swap_hyperparameters(&bad), "{field} = {v}");
        assert_eq!(gp.hyperparameters(), &hp);
        assert_eq!(gp.alpha(), &alpha[..]);
    }
    let mut good = hp.clone();
    good.log_signal = 0.1;
    assert!(gp.swap_hyperparameters(&good));
}

#[test]
fn fit_names_the_bad_row() {
    for kind in KINDS {
        let mut m = Any::new(kind, small(kind), 2, 2).unwrap();
        let before = m.json();
        let mut x = DMatrix::from_fn(10, 2, |i, j| (i + j) as f64 * 0.1);
        let mut y = DMatrix::from_fn(10, 2, |i, _| i as f64 * 0.1);
        x[(3, 1)] = f64::NAN;
        let msg = m.fit(&x, &y).unwrap_err().to_string();
        assert!(
            msg.contains("row 3") && msg.contains("not finite"),
            "{kind:?}: {msg}"
        );
        x[(3, 1)] = 0.0;
        y[(7, 0)] = 1e200;
        let msg = m.fit(&x, &y).unwrap_err().to_string();
        assert!(
            msg.contains("row 7") && msg.contains("too large"),
            "{kind:?}: {msg}"
        );
        assert_eq!(m.json(), before);
    }
}

#[test]
fn the_outlier_gate_is_off_by_default_and_refuses_and_counts_when_on() {
    for kind in KINDS {
        // Off by default: a residual of 50 (hundreds of standard deviations) is learned.
        let mut m = trained(kind, small(kind));
        let x = [0.3, -0.4];
        let far = [f2(&x) + 50.0, 1.0 - f2(&x)];
        assert!(m.update(&x, &far).is_ok(), "{kind:?}");
        assert_eq!(m.outliers(), 0);
        // On: refused, counted, and nothing else changes.
        let cfg = GpConfig {
            outlier_gate: Some(6.0),
            ..small(kind)
        };
        let mut m = trained(kind, cfg);
        let before = m.json();
        match m.update(&x, &far) {
            Err(GpError::Outlier {
                output,
                score,
                limit,
            }) => {
                assert_eq!(output, 0, "{kind:?}");
                assert!(score > 6.0 && limit == 6.0, "{score}");
            }
            other => panic!("{kind:?}: {other:?}"),
        }
        assert_eq!(m.outliers(), 1);
        let strip = |s: &str| {
            let mut v: Value = serde_json::from_str(s).unwrap();
            v.as_object_mut().unwrap().remove("outliers");
            v
        };
        assert_eq!(strip(&m.json()), strip(&before), "{kind:?}");
        assert!(m.json().contains("\"outliers\":1"));
        // A sample that fits is learned.
        let near = [f2(&x) + 0.01, 1.0 - f2(&x)];
        assert!(m.update(&x, &near).is_ok(), "{kind:?}");
        assert_eq!(m.outliers(), 1);
    }
}

#[test]
fn a_prediction_that_would_not_be_finite_is_an_error() {
    // A valid saved model: a coefficient near MAX_STATE and norm_out = 1e100 give a
    // correction of ~1e300, which on top of a prior of 1.7e308 overflows.
    let cfg = GpConfig {
        optimise: false,
        norm_out: Some(vec![1e100]),
        ..small(Kind::Sogp)
    };
    let mut m = Sogp::new(cfg, 2, 1).unwrap();
    m.update(&[0.0, 0.0], &[1e60]).unwrap();
    let mut doc: Value = serde_json::from_str(&m.to_json().unwrap()).unwrap();
    doc["outputs"][0]["alpha"][0] = Value::from(9e199);
    let mut m = Sogp::from_json(&doc.to_string()).unwrap();
    let (mut mean, mut var) = ([0.0], [0.0]);
    m.predict(&[0.0, 0.0], &mut mean, &mut var).unwrap();
    assert!(mean[0] > 1e299 && mean[0].is_finite());
    m.set_prior(Some(Arc::new(|_: &[f64], out: &mut [f64]| {
        out[0] = f64::MAX
    })));
    match m.predict(&[0.0, 0.0], &mut mean, &mut var) {
        Err(GpError::NonFiniteResult { name, index, .. }) => {
            assert_eq!((name, index), ("mean_out", 0));
        }
        other => panic!("{other:?}"),
    }
}

#[test]
fn loads_name_an_out_of_range_field_and_saves_round_trip_atomically() {
    // (Saving a model holding a non-finite number, which the public API can no longer
    // produce, is refused naming the field: see the unit test in `sogp.rs`.)
    let cfg = GpConfig {
        optimise: false,
        ..small(Kind::Sogp)
    };
    let mut m = Sogp::new(cfg, 2, 1).unwrap();
    m.update(&[0.0, 0.0], &[1.0]).unwrap();
    let json = m.to_json().unwrap();
    let mut doc: Value = serde_json::from_str(&json).unwrap();
    // 1e200 is above MAX_MAGNITUDE for a stored input.
    doc["outputs"][0]["bv"][0] = Value::from(1e200);
    let msg = Sogp::from_json(&doc.to_string()).unwrap_err().to_string();
    assert!(msg.contains("outputs[0].bv[0]"), "{msg}");
    let path = std::env::temp_dir().join(format!("invdyn-sogp-save-{}.json", std::process::id()));
    m.save(&path).unwrap();
    assert_eq!(std::fs::read_to_string(&path).unwrap(), json);
    let loaded = Sogp::load(&path).unwrap();
    assert_eq!(loaded.to_json().unwrap(), json);
    std::fs::remove_file(&path).ok();
}
