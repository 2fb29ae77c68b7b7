//! Hardened entry points (issue 14): sizes are checked against documented limits before
//! anything is allocated; every configuration number is checked; `update` and `query`
//! are transactional (non-finite, too large and overflowing samples are refused and the
//! model is bit-identical to before, rolled back from preallocated storage where the
//! overflow only shows after the update); the optional outlier gate refuses and counts
//! samples; predictions are never silently non-finite.

mod common;

use common::{Rng, cross};
use invdyn_lwpr::{
    Kernel, Lwpr, LwprConfig, LwprError, MAX_INPUTS, MAX_MAGNITUDE, MAX_RFS, MatrixSpec, NormSpec,
    PoolFullPolicy, Prior,
};

fn config_error(config: LwprConfig, n_in: usize, n_out: usize) -> String {
    match Lwpr::new(config, n_in, n_out) {
        Err(LwprError::InvalidConfig(m)) => m,
        Err(e) => panic!("not a configuration error: {e}"),
        Ok(_) => panic!("accepted"),
    }
}

fn trained(config: LwprConfig, n_out: usize, n: usize, seed: u64) -> Lwpr {
    let mut model = Lwpr::new(config, 2, n_out).unwrap();
    let mut rng = Rng::new(seed);
    for _ in 0..n {
        let x = [rng.range(-1.0, 1.0), rng.range(-1.0, 1.0)];
        let y: Vec<f64> = (0..n_out)
            .map(|d| cross(x[0], x[1]) * (d + 1) as f64 + 0.05 * rng.normal())
            .collect();
        model.update(&x, &y).unwrap();
    }
    model
}

fn tuned() -> LwprConfig {
    LwprConfig {
        init_d: MatrixSpec::Scalar(50.0),
        init_alpha: MatrixSpec::Scalar(250.0),
        w_gen: 0.2,
        ..LwprConfig::default()
    }
}

#[test]
fn sizes_are_checked_against_the_limits_before_allocation() {
    // the reproducer: max_rfs = u64::MAX was a "capacity overflow" panic
    let c = LwprConfig::from_toml_str("max_rfs = 18446744073709551615").unwrap();
    let m = config_error(c, 18, 6);
    assert!(
        m.contains("`max_rfs` = 18446744073709551615") && m.contains(&MAX_RFS.to_string()),
        "{m}"
    );
    // Lwpr(10**6, 1) aborted the Python interpreter
    let m = config_error(LwprConfig::default(), 1_000_000, 1);
    assert!(
        m.contains("`n_in` = 1000000") && m.contains(&MAX_INPUTS.to_string()),
        "{m}"
    );
    let m = config_error(LwprConfig::default(), 2, 1_000_000);
    assert!(m.contains("`n_out` = 1000000") && m.contains("1024"), "{m}");
    // within every single limit, but the pools would need ~9.5 GiB
    let big = LwprConfig {
        max_rfs: 100_000,
        ..LwprConfig::default()
    };
    let m = config_error(big, 18, 6);
    assert!(
        m.contains("`max_rfs` = 100000")
            && m.contains("MAX_MODEL_BYTES")
            && m.contains("2.0 GiB")
            && m.contains("9.5 GiB"),
        "{m}"
    );
    // a full metric multiplies the per-RF size by n_in
    let full = LwprConfig {
        max_rfs: 10_000,
        diag_only: false,
        init_d: MatrixSpec::Scalar(25.0),
        ..LwprConfig::default()
    };
    assert!(Lwpr::new(full.clone(), 21, 7).is_err());
    assert!(
        Lwpr::new(
            LwprConfig {
                max_rfs: 500,
                ..full
            },
            21,
            7
        )
        .is_ok()
    );
    // max_projections above n_in means n_in (no arithmetic on the huge value)
    let c = LwprConfig {
        max_projections: Some(usize::MAX),
        ..LwprConfig::default()
    };
    assert_eq!(Lwpr::new(c, 3, 1).unwrap().stats().max_projections, 3);
    let m = config_error(
        LwprConfig {
            max_projections: Some(0),
            ..LwprConfig::default()
        },
        3,
        1,
    );
    assert!(m.contains("`max_projections` = 0"), "{m}");
    // the largest accepted sizes
    assert!(
        Lwpr::new(
            LwprConfig {
                max_rfs: MAX_RFS,
                ..LwprConfig::default()
            },
            1,
            1
        )
        .is_ok()
    );
}

#[test]
fn every_configuration_number_is_checked() {
    // (TOML, key the error must name)
    let cases = [
        ("norm_out = 1e-320", "`norm_out` = 1e-320"),
        ("norm_out = 1e101", "`norm_out` = 1e101"),
        ("norm_in = [1.0, 0.0]", "`norm_in[1]` = 0"),
        ("norm_in = [1.0, nan]", "`norm_in[1]` = NaN"),
        ("w_gen = 1.0", "`w_gen` = 1"),
        ("w_gen = 0.0", "`w_gen` = 0"),
        ("w_gen = nan", "`w_gen` = NaN"),
        ("w_prune = 0.0", "`w_prune` = 0"),
        ("penalty = -1.0", "`penalty` = -1"),
        ("meta_rate = inf", "`meta_rate` = inf"),
        ("init_lambda = 0.0", "`init_lambda` = 0"),
        ("final_lambda = 1.5", "`final_lambda` = 1.5"),
        ("tau_lambda = -0.1", "`tau_lambda` = -0.1"),
        ("init_S2 = 5e-324", "`init_S2` = 5e-324"),
        ("init_S2 = 0.0", "`init_S2` = 0"),
        ("add_threshold = 0.0", "`add_threshold` = 0"),
        ("cutoff = 2.0", "`cutoff` = 2"),
        ("prior_weight = -1.0", "`prior_weight` = -1"),
        ("prior_tol = 0.0", "`prior_tol` = 0"),
        ("outlier_gate = 0.0", "`outlier_gate` = 0"),
        ("outlier_gate = nan", "`outlier_gate` = NaN"),
        ("init_D = -1.0", "`init_D` must be positive definite"),
        ("init_D = [1.0, -2.0]", "diagonal entry -2"),
        (
            "init_D = [1.0, inf]",
            "`init_D` has a non-finite entry (inf)",
        ),
        ("init_alpha = 0.0", "`init_alpha` entries must be positive"),
    ];
    for (text, expected) in cases {
        let c = LwprConfig::from_toml_str(text).unwrap();
        let m = config_error(c, 2, 1);
        assert!(m.contains(expected), "{text}: {m}");
    }
    // the limits of the normalisation are accepted
    let c = LwprConfig::from_toml_str("norm_in = [1e-100, 1e100]\noutlier_gate = 4.0").unwrap();
    assert!(Lwpr::new(c, 2, 1).is_ok());
    // "std" of an exactly constant column (or one below MIN_NORM) becomes 1
    let mut c = LwprConfig::from_toml_str("norm_in = \"std\"\nnorm_out = \"std\"").unwrap();
    c.resolve_std(&[1e-120, 0.5, f64::INFINITY], &[1e120]);
    assert_eq!(c.norm_in, NormSpec::List(vec![1.0, 0.5, 1.0]));
    assert_eq!(c.norm_out, NormSpec::List(vec![1.0]));
}

#[test]
fn too_large_samples_are_refused_and_do_not_poison_the_model() {
    let mut model = trained(tuned(), 2, 1500, 3);
    let mut reference = model.clone();
    let before = model.to_json().unwrap();
    // the reproducer: one update(x, [1e200, 1e200]) poisoned the model for good
    let e = model.update(&[0.1, 0.2], &[1e200, 1e200]).unwrap_err();
    assert!(
        matches!(
            e,
            LwprError::TooLarge {
                name: "y",
                index: 0,
                ..
            }
        ),
        "{e}"
    );
    assert!(e.to_string().contains("MAX_MAGNITUDE"), "{e}");
    for x in [[1e200, 0.0], [0.0, -1e61]] {
        let e = model.update(&x, &[0.0, 0.0]).unwrap_err();
        assert!(matches!(e, LwprError::TooLarge { name: "x", .. }), "{e}");
        assert!(matches!(
            model.query(&x, &mut [0.0; 2]),
            Err(LwprError::TooLarge { name: "x", .. })
        ));
    }
    assert_eq!(model.to_json().unwrap(), before);
    // just within the limit is learned, and a model that saw it still predicts finitely
    let mut edge = model.clone();
    edge.update(&[0.1, 0.2], &[MAX_MAGNITUDE, -MAX_MAGNITUDE])
        .unwrap();
    let mut y = [0.0; 2];
    edge.predict(&[0.1, 0.2], &mut y).unwrap();
    assert!(y.iter().all(|v| v.is_finite()), "{y:?}");
    assert!(Lwpr::from_json(&edge.to_json().unwrap()).is_ok());
    // the refused samples did not change the learning: the next 20 good updates give
    // exactly what a model that never saw them gives
    let mut rng = Rng::new(99);
    for _ in 0..20 {
        let x = [rng.range(-1.0, 1.0), rng.range(-1.0, 1.0)];
        let t = [cross(x[0], x[1]), 2.0 * cross(x[0], x[1])];
        let a = model.update(&x, &t).unwrap().to_vec();
        let b = reference.update(&x, &t).unwrap().to_vec();
        assert_eq!(a, b);
        assert!(a.iter().all(|v| v.is_finite() && v.abs() < 10.0), "{a:?}");
    }
    let mut conf = [0.0; 2];
    model
        .predict_with_confidence(&[0.0, 0.0], &mut y, &mut conf, &mut [0.0; 2])
        .unwrap();
    assert!(conf.iter().all(|c| c.is_finite()), "{conf:?}");

    // the limit also applies after normalisation: y / norm_out = 1e70
    let mut small = Lwpr::new(
        LwprConfig {
            norm_out: NormSpec::Value(1e-50),
            ..LwprConfig::default()
        },
        1,
        1,
    )
    .unwrap();
    assert!(matches!(
        small.update(&[0.0], &[1e20]),
        Err(LwprError::TooLarge {
            name: "y",
            norm: "norm_out",
            ..
        })
    ));
    assert!(small.update(&[0.0], &[1e-45]).is_ok());
}

/// A prior whose slope is `slope[d]` for output `d` (analytic).
struct Steep(Vec<f64>);

impl Prior for Steep {
    fn value(&self, x: &[f64], y: &mut [f64]) {
        for (d, v) in y.iter_mut().enumerate() {
            *v = self.0[d] * x[0];
        }
    }
    fn slope(&self, _x: &[f64], jac: &mut [f64]) -> bool {
        let n = jac.len() / self.0.len();
        for (i, j) in jac.iter_mut().enumerate() {
            *j = if i % n == 0 { self.0[i / n] } else { 0.0 };
        }
        true
    }
}

#[test]
fn a_creation_that_would_overflow_is_rolled_back() {
    // A metric of 1e-300 makes a prior RF's variance 1e300, so the slope statistics of
    // output 1 (slope 1e10) overflow when the RF is created; output 0 (slope 1) is fine
    // but must be undone as well.
    let config = LwprConfig {
        init_d: MatrixSpec::Scalar(1e-300),
        ..LwprConfig::default()
    };
    let mut model = Lwpr::new(config, 2, 2)
        .unwrap()
        .with_prior(Steep(vec![1.0, 1e10]));
    let fresh = model.to_json().unwrap();
    let e = model.update(&[0.5, 0.5], &[0.5, 1.0]).unwrap_err();
    assert!(
        matches!(
            e,
            LwprError::NonFiniteUpdate {
                output: 1,
                field: "SXresYres"
            }
        ),
        "{e}"
    );
    assert!(e.to_string().contains("model is unchanged"), "{e}");
    assert_eq!(model.to_json().unwrap(), fresh);
    assert_eq!((model.n_data(), model.total_rfs()), (0, 0));
    assert_eq!(model.stats().outputs[0].created_from_prior, 0);
    let mut y = [0.0; 2];
    assert!(matches!(
        model.query(&[0.5, 0.5], &mut y),
        Err(LwprError::NonFiniteUpdate { output: 1, .. })
    ));
    assert_eq!(model.to_json().unwrap(), fresh);
    // with a reasonable prior the same model learns
    model.set_prior(Steep(vec![1.0, 2.0]));
    assert!(model.update(&[0.5, 0.5], &[0.5, 1.0]).is_ok());
    assert_eq!(model.total_rfs(), 2);
}

/// The JSON of `model` with every stored `var_x` of output `dim`'s receptive fields set
/// to 1e308: finite, valid, but the next update of such an RF overflows.
fn poisoned(model: &Lwpr, dim: usize) -> Lwpr {
    let mut v: serde_json::Value = serde_json::from_str(&model.to_json().unwrap()).unwrap();
    let var = &mut v["outputs"][dim]["fields"]["var_x"];
    for x in var.as_array_mut().unwrap() {
        *x = serde_json::json!(1e308);
    }
    Lwpr::from_json(&v.to_string()).unwrap()
}

/// Finds a sample (seeded scan) that changes the counter of output 0 on the healthy
/// `model` and that `bad` refuses.
fn find_sample(
    model: &Lwpr,
    bad: &Lwpr,
    counter: fn(&invdyn_lwpr::OutputStats) -> u64,
) -> ([f64; 2], [f64; 2]) {
    let mut rng = Rng::new(7);
    let count = |m: &Lwpr| counter(&m.stats().outputs[0]);
    for _ in 0..20_000 {
        let x = [rng.range(-1.2, 1.2), rng.range(-1.2, 1.2)];
        let y = [cross(x[0], x[1]), 0.0];
        let mut copy = model.clone();
        copy.update(&x, &y).unwrap();
        if count(&copy) > count(model) && bad.clone().update(&x, &y).is_err() {
            return (x, y);
        }
    }
    panic!("no sample found");
}

#[test]
fn a_failing_output_rolls_back_creation_pruning_and_replacement_of_the_others() {
    type Counter = fn(&invdyn_lwpr::OutputStats) -> u64;
    let cases: [(&str, LwprConfig, Counter); 3] = [
        (
            "creation",
            LwprConfig {
                max_rfs: 400,
                ..tuned()
            },
            |s| s.created,
        ),
        (
            "pruning",
            LwprConfig {
                w_prune: 0.3,
                ..tuned()
            },
            |s| s.pruned,
        ),
        (
            "replacement",
            LwprConfig {
                max_rfs: 6,
                pool_full: PoolFullPolicy::ReplaceWeakest,
                ..tuned()
            },
            |s| s.replaced,
        ),
    ];
    for (name, config, counter) in cases {
        // output 1 learns a constant and is poisoned: every update of one of its RFs
        // overflows after output 0 has changed
        let mut model = Lwpr::new(config, 2, 2).unwrap();
        let mut rng = Rng::new(5);
        for _ in 0..600 {
            let x = [rng.range(-1.0, 1.0), rng.range(-1.0, 1.0)];
            model.update(&x, &[cross(x[0], x[1]), 0.0]).unwrap();
        }
        let mut bad = poisoned(&model, 1);
        let (x, y) = find_sample(&model, &bad, counter);
        let before = bad.to_json().unwrap();
        let e = bad.update(&x, &y).unwrap_err();
        assert!(
            matches!(
                e,
                LwprError::NonFiniteUpdate {
                    output: 1,
                    field: "var_x"
                }
            ),
            "{name}: {e}"
        );
        assert_eq!(bad.to_json().unwrap(), before, "{name}");
        assert_eq!(
            counter(&bad.stats().outputs[0]),
            counter(&model.stats().outputs[0]),
            "{name}"
        );
    }
}

#[test]
fn input_statistics_that_would_overflow_are_refused() {
    let model = trained(LwprConfig::default(), 1, 50, 1);
    let mut v: serde_json::Value = serde_json::from_str(&model.to_json().unwrap()).unwrap();
    v["var_x"][1] = serde_json::json!(1e307);
    let mut model = Lwpr::from_json(&v.to_string()).unwrap();
    let before = model.to_json().unwrap();
    let e = model.update(&[0.1, 0.2], &[0.3]).unwrap_err();
    assert!(
        matches!(
            e,
            LwprError::NonFiniteResult {
                name: "input_var",
                index: 1,
                ..
            }
        ),
        "{e}"
    );
    assert_eq!(model.to_json().unwrap(), before);
}

#[test]
fn repeated_identical_samples_stay_finite() {
    // fast forgetting: without a floor the projection variance SSs2 of a sample that
    // never moves decays below the smallest normal number within a few thousand
    // updates, and 1 / SSs2 becomes infinite
    for kernel in [Kernel::Gaussian, Kernel::Bisquare] {
        let config = LwprConfig {
            init_lambda: 0.8,
            final_lambda: 0.8,
            kernel,
            ..LwprConfig::default()
        };
        let mut model = Lwpr::new(config, 2, 1).unwrap();
        for i in 0..6000 {
            let p = model.update(&[0.25, -0.5], &[1.5]).unwrap();
            assert!(p[0].is_finite(), "update {i}: {p:?}");
        }
        let mut y = [0.0];
        model.predict(&[0.25, -0.5], &mut y).unwrap();
        assert!((y[0] - 1.5).abs() < 1e-9, "{y:?}");
        let rf = model.receptive_field(0, 0).unwrap();
        assert!(
            rf.ss_s2().iter().all(|s| *s >= f64::MIN_POSITIVE),
            "{:?}",
            rf.ss_s2()
        );
        let copy = Lwpr::from_json(&model.to_json().unwrap()).unwrap();
        assert_eq!(copy.to_json().unwrap(), model.to_json().unwrap());
    }
}

#[test]
fn predictions_are_never_silently_non_finite() {
    let model =
        Lwpr::new(LwprConfig::default(), 2, 2)
            .unwrap()
            .with_prior(|x: &[f64], y: &mut [f64]| {
                y[0] = x[0];
                y[1] = if x[0] > 3.0 { f64::NAN } else { x[1] };
            });
    let (mut y, mut c, mut w, mut j) = ([0.0; 2], [0.0; 2], [0.0; 2], [0.0; 4]);
    model.predict(&[0.5, 0.5], &mut y).unwrap();
    assert_eq!(y, [0.5, 0.5]);
    let far = [5.0, 0.5];
    for r in [
        model.predict(&far, &mut y),
        model.predict_with_confidence(&far, &mut y, &mut c, &mut w),
        model.predict_jacobian(&far, &mut y, &mut j),
    ] {
        assert!(
            matches!(
                r,
                Err(LwprError::NonFiniteResult {
                    name: "y",
                    index: 1,
                    ..
                })
            ),
            "{r:?}"
        );
    }
    // an uncovered output has an infinite confidence, which is not an error
    let plain = Lwpr::new(LwprConfig::default(), 2, 1).unwrap();
    plain
        .predict_with_confidence(&[0.0, 0.0], &mut [0.0], &mut c[..1], &mut w[..1])
        .unwrap();
    assert_eq!(c[0], f64::INFINITY);
}

/// A noisy sinusoid with `rate` gross outliers (+-50).
fn stream(n: usize, rate: f64, seed: u64) -> Vec<([f64; 1], [f64; 1], bool)> {
    let mut rng = Rng::new(seed);
    (0..n)
        .map(|_| {
            let x = rng.range(-1.0, 1.0);
            let mut y = (3.0 * x).sin() + 0.05 * rng.normal();
            let outlier = rng.uniform() < rate;
            if outlier {
                y += if rng.uniform() < 0.5 { 50.0 } else { -50.0 };
            }
            ([x], [y], outlier)
        })
        .collect()
}

fn sine_error(model: &Lwpr) -> f64 {
    let mut y = [0.0];
    (0..101)
        .map(|i| {
            let x = -0.95 + 0.019 * i as f64;
            model.predict(&[x], &mut y).unwrap();
            (y[0] - (3.0 * x).sin()).powi(2)
        })
        .sum::<f64>()
        / 101.0
}

#[test]
fn the_outlier_gate_refuses_and_counts_far_samples() {
    let base = LwprConfig {
        init_d: MatrixSpec::Scalar(50.0),
        ..LwprConfig::default()
    };
    let gated = LwprConfig {
        outlier_gate: Some(5.0),
        ..base.clone()
    };
    let clean = stream(3000, 0.0, 1);
    let mut off = Lwpr::new(base.clone(), 1, 1).unwrap();
    let mut on = Lwpr::new(gated, 1, 1).unwrap();
    for (x, y, _) in &clean {
        off.update(x, y).unwrap();
        on.update(x, y).unwrap();
    }
    // on clean data the gate refuses (almost) nothing
    assert!(on.n_outliers() <= 5, "{}", on.n_outliers());
    // a gross outlier inside the coverage: refused and counted, the learned state kept
    let json_without_count = |m: &Lwpr| {
        let mut v: serde_json::Value = serde_json::from_str(&m.to_json().unwrap()).unwrap();
        v.as_object_mut().unwrap().remove("outliers");
        v
    };
    let (before, count, n_data) = (json_without_count(&on), on.n_outliers(), on.n_data());
    let mut expected = [0.0];
    on.predict(&[0.3], &mut expected).unwrap();
    let p = on
        .update(&[0.3], &[(0.9f64).sin() + 40.0])
        .unwrap()
        .to_vec();
    assert!((p[0] - expected[0]).abs() < 1e-9, "{p:?} {expected:?}");
    assert_eq!((on.n_outliers(), on.n_data()), (count + 1, n_data));
    assert_eq!(on.stats().outliers, count + 1);
    assert_eq!(json_without_count(&on), before);
    // off (the default), the same sample is learned
    let n = off.n_data();
    off.clone()
        .update(&[0.3], &[(0.9f64).sin() + 40.0])
        .unwrap();
    let mut learned = off.clone();
    learned.update(&[0.3], &[(0.9f64).sin() + 40.0]).unwrap();
    assert_eq!((learned.n_data(), learned.n_outliers()), (n + 1, 0));
    // outside the coverage nothing is gated: a new receptive field is created there
    let rfs = on.total_rfs();
    on.update(&[3.0], &[100.0]).unwrap();
    assert_eq!(on.total_rfs(), rfs + 1);
    // the count is saved and loaded
    let copy = Lwpr::from_json(&on.to_json().unwrap()).unwrap();
    assert_eq!(copy.n_outliers(), on.n_outliers());

    // after a clean start, 5 % gross outliers: the gate refuses them and keeps the fit
    let clean = stream(1500, 0.0, 2);
    let dirty = stream(4500, 0.05, 3);
    let mut off = Lwpr::new(base.clone(), 1, 1).unwrap();
    let mut on = Lwpr::new(
        LwprConfig {
            outlier_gate: Some(5.0),
            ..base
        },
        1,
        1,
    )
    .unwrap();
    for (x, y, _) in clean.iter().chain(&dirty) {
        off.update(x, y).unwrap();
        on.update(x, y).unwrap();
    }
    let outliers = dirty.iter().filter(|s| s.2).count() as u64;
    let (e_off, e_on) = (sine_error(&off), sine_error(&on));
    eprintln!(
        "gate: {} refused, {outliers} outliers; mse off {e_off:.5}, on {e_on:.5}",
        on.n_outliers()
    );
    assert!(
        on.n_outliers() >= outliers * 9 / 10 && on.n_outliers() <= outliers + 20,
        "{} refused of {outliers}",
        on.n_outliers()
    );
    assert!(
        e_on < 0.01 && e_on < 0.1 * e_off,
        "mse with the gate {e_on}, without {e_off}"
    );
}
