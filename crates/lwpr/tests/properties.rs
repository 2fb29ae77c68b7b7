//! Property tests (issue 14): any sequence of finite updates, with values of every
//! magnitude from 1e-320 to 1e300 (most of the huge ones beyond `MAX_MAGNITUDE`),
//! exact zeros and runs of repeated identical samples, on several configurations,
//! leaves every prediction at the learned inputs finite and the model savable and
//! loadable (bit-identically); every refused update or query leaves the model exactly
//! as it was.

use invdyn_lwpr::{
    Kernel, Lwpr, LwprConfig, LwprError, MAX_MAGNITUDE, MatrixSpec, NormSpec, PoolFullPolicy,
};
use proptest::prelude::*;

/// A finite value of any magnitude.
fn value() -> impl Strategy<Value = f64> {
    let sign = prop_oneof![Just(1.0), Just(-1.0)];
    prop_oneof![
        6 => -2.0..2.0f64,
        1 => Just(0.0),
        1 => (sign.clone(), 0.0..300.0f64).prop_map(|(s, e)| s * 10f64.powf(e)),
        1 => (sign.clone(), 0.0..320.0f64).prop_map(|(s, e)| s * 10f64.powf(-e)),
        1 => (sign, 0.999..1.001f64).prop_map(|(s, f)| s * f * MAX_MAGNITUDE),
    ]
}

/// One step: a sample, then how many times it is repeated.
fn step(n_in: usize, n_out: usize) -> impl Strategy<Value = (Vec<f64>, Vec<f64>, usize)> {
    (
        prop::collection::vec(value(), n_in),
        prop::collection::vec(value(), n_out),
        prop_oneof![8 => Just(1usize), 1 => 2..40usize],
    )
}

type Case = (
    usize,
    usize,
    usize,
    bool,
    Vec<(Vec<f64>, Vec<f64>, usize)>,
    Vec<Vec<f64>>,
);

/// A configuration, the sizes, whether a prior is attached, the samples and queries.
fn case() -> impl Strategy<Value = Case> {
    (0..8usize, 1..4usize, 1..3usize, any::<bool>()).prop_flat_map(|(cfg, n_in, n_out, prior)| {
        (
            Just(cfg),
            Just(n_in),
            Just(n_out),
            Just(prior),
            prop::collection::vec(step(n_in, n_out), 1..60),
            prop::collection::vec(prop::collection::vec(value(), n_in), 0..10),
        )
    })
}

fn config(i: usize, n_in: usize, n_out: usize) -> LwprConfig {
    let tuned = LwprConfig {
        init_d: MatrixSpec::Scalar(50.0),
        init_alpha: MatrixSpec::Scalar(250.0),
        w_gen: 0.2,
        ..LwprConfig::default()
    };
    match i {
        0 => LwprConfig::default(),
        1 => tuned,
        2 => LwprConfig {
            meta: true,
            diag_only: false,
            ..tuned
        },
        3 => LwprConfig {
            kernel: Kernel::Bisquare,
            w_prune: 0.3,
            ..tuned
        },
        4 => LwprConfig {
            init_lambda: 0.8,
            final_lambda: 0.8,
            ..tuned
        },
        5 => LwprConfig {
            max_rfs: 4,
            pool_full: PoolFullPolicy::ReplaceWeakest,
            ..tuned
        },
        6 => LwprConfig {
            outlier_gate: Some(3.0),
            ..tuned
        },
        _ => LwprConfig {
            norm_in: NormSpec::List((0..n_in).map(|i| 10f64.powi(3 - 3 * i as i32)).collect()),
            norm_out: NormSpec::List((0..n_out).map(|i| 10f64.powi(2 * i as i32 - 1)).collect()),
            ..tuned
        },
    }
}

fn predict_all(m: &Lwpr, xs: &[Vec<f64>]) -> Vec<f64> {
    let mut out = Vec::new();
    let mut y = vec![0.0; m.n_out()];
    for x in xs {
        m.predict(x, &mut y)
            .unwrap_or_else(|e| panic!("predict at {x:?}: {e}"));
        assert!(y.iter().all(|v| v.is_finite()), "{x:?} -> {y:?}");
        out.extend_from_slice(&y);
    }
    out
}

fn run(
    cfg: usize,
    n_in: usize,
    n_out: usize,
    prior: bool,
    steps: Vec<(Vec<f64>, Vec<f64>, usize)>,
    queries: Vec<Vec<f64>>,
) -> Result<(), TestCaseError> {
    let mut m = Lwpr::new(config(cfg, n_in, n_out), n_in, n_out).unwrap();
    if prior {
        m.set_prior(|x: &[f64], y: &mut [f64]| {
            let s: f64 = x.iter().map(|v| v.clamp(-1e3, 1e3)).sum();
            for (i, v) in y.iter_mut().enumerate() {
                *v = 0.5 * s + i as f64;
            }
        });
    }
    let mut learned: Vec<Vec<f64>> = Vec::new();
    let mut y = vec![0.0; n_out];
    for (i, (x, t, repeat)) in steps.iter().enumerate() {
        for _ in 0..*repeat {
            let before = m.to_json().unwrap();
            let (n_data, n_outliers) = (m.n_data(), m.n_outliers());
            match m.update(x, t) {
                Ok(p) => {
                    prop_assert!(p.iter().all(|v| v.is_finite()), "update {i}: {p:?}");
                    if m.n_outliers() > n_outliers {
                        prop_assert_eq!(m.n_data(), n_data);
                    } else {
                        prop_assert_eq!(m.n_data(), n_data + 1);
                        learned.push(x.clone());
                    }
                }
                Err(e) => {
                    prop_assert!(
                        matches!(
                            e,
                            LwprError::TooLarge { .. }
                                | LwprError::NonFiniteUpdate { .. }
                                | LwprError::NonFiniteResult { .. }
                        ),
                        "update {i}: {e}"
                    );
                    prop_assert_eq!(
                        m.to_json().unwrap(),
                        before,
                        "update {} changed the model: {}",
                        i,
                        e
                    );
                }
            }
        }
        if let Some(q) = queries.get(i) {
            let before = m.to_json().unwrap();
            if let Err(e) = m.query(q, &mut y) {
                prop_assert_eq!(
                    m.to_json().unwrap(),
                    before,
                    "query {} changed the model: {}",
                    i,
                    e
                );
            } else {
                prop_assert!(y.iter().all(|v| v.is_finite()));
            }
        }
    }
    // every prediction at a learned input is finite, and the model saves and loads
    let p = predict_all(&m, &learned);
    let text = m.to_json().unwrap();
    let copy = Lwpr::from_json(&text).unwrap_or_else(|e| panic!("reload: {e}"));
    prop_assert_eq!(copy.to_json().unwrap(), text);
    if !prior {
        prop_assert_eq!(predict_all(&copy, &learned), p);
    }
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 192, ..ProptestConfig::default() })]

    #[test]
    fn finite_updates_keep_the_model_finite_and_refusals_change_nothing(
        (cfg, n_in, n_out, prior, steps, queries) in case()
    ) {
        run(cfg, n_in, n_out, prior, steps, queries)?;
    }

    /// Samples near the data's scale with occasional gross values: mostly accepted.
    #[test]
    fn moderate_streams_are_learned(
        cfg in 0..8usize,
        xs in prop::collection::vec((-3.0..3.0f64, -3.0..3.0f64, -50.0..50.0f64), 20..150),
    ) {
        let steps: Vec<_> = xs
            .iter()
            .map(|&(a, b, c)| (vec![a, b], vec![(2.0 * a).sin() * b + 0.01 * c], 1))
            .collect();
        run(cfg, 2, 1, false, steps, vec![])?;
    }
}
