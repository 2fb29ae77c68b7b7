//! Invariants of the algorithm: predictions are weighted means of the local models (3.7),
//! an RF's weights and counts decay by its forgetting factors, creation and pruning keep
//! the counts consistent, the Jacobian is the derivative of the prediction, every
//! variant (full metric, meta learning, bisquare kernel, projections, normalisation)
//! learns, bad input is rejected without touching the model, and `predict` is usable
//! from several threads at once.

mod common;

use common::{Rng, cross, cross_grid, cross_run, cross_tuned, nmse};
use invdyn_lwpr::{Kernel, Lwpr, LwprConfig, LwprError, MatrixSpec, NormSpec, PoolFullPolicy};

fn trained(config: LwprConfig, n: usize, seed: u64) -> Lwpr {
    let mut model = Lwpr::new(config, 2, 1).unwrap();
    let mut rng = Rng::new(seed);
    for _ in 0..n {
        let x = [rng.range(-1.0, 1.0), rng.range(-1.0, 1.0)];
        let y = cross(x[0], x[1]) + 0.1 * rng.normal();
        model.update(&x, &[y]).unwrap();
    }
    model
}

#[test]
fn predictions_are_weighted_means_of_local_models() {
    let model = trained(cross_tuned(), 2000, 7);
    let cutoff = model.config().cutoff;
    let mut y = [0.0];
    for (x, _) in cross_grid().iter().step_by(37) {
        model.predict(x, &mut y).unwrap();
        let (mut sw, mut swy) = (0.0, 0.0);
        let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
        for k in 0..model.num_rfs(0).unwrap() {
            let rf = model.receptive_field(0, k).unwrap();
            let w = rf.activation(x).unwrap();
            if w > cutoff && rf.trustworthy() {
                let yk = rf.local_prediction(x).unwrap();
                sw += w;
                swy += w * yk;
                lo = lo.min(yk);
                hi = hi.max(yk);
            }
        }
        assert!(sw > 0.0);
        let expect = swy / sw;
        assert!(
            (y[0] - expect).abs() <= 1e-12 * (1.0 + expect.abs()),
            "{} vs {expect}",
            y[0]
        );
        assert!(y[0] >= lo - 1e-12 && y[0] <= hi + 1e-12);
    }
}

#[test]
fn statistics_decay_by_the_forgetting_factors() {
    let config = LwprConfig::default();
    let (tau, fin) = (config.tau_lambda, config.final_lambda);
    let mut model = trained(config, 500, 3);
    let mut rng = Rng::new(99);
    let mut checked_active = 0;
    let mut checked_idle = 0;
    for _ in 0..200 {
        let x = [rng.range(-1.0, 1.0), rng.range(-1.0, 1.0)];
        let y = [cross(x[0], x[1])];
        let rfs_before = model.num_rfs(0).unwrap();
        let k = (rng.next_u64() as usize) % rfs_before;
        let rf = model.receptive_field(0, k).unwrap();
        let w = rf.activation(&x).unwrap();
        let (sum_w, n_data, lambda) = (
            rf.sum_w().to_vec(),
            rf.n_data().to_vec(),
            rf.lambda().to_vec(),
        );
        let centre = rf.centre().to_vec();
        let beta0 = rf.beta0();
        let r = rf.n_projections();
        model.update(&x, &y).unwrap();
        // creation appends and the defaults never prune, so index k is the same RF
        let rf = model.receptive_field(0, k).unwrap();
        assert_eq!(rf.centre(), &centre[..]);
        assert_eq!(
            rf.n_projections(),
            r,
            "2-D RFs start with the full 2 projections"
        );
        for j in 0..r {
            if w > 0.001 {
                assert_eq!(rf.sum_w()[j], sum_w[j] * lambda[j] + w);
                assert_eq!(rf.n_data()[j], n_data[j] * lambda[j] + 1.0);
                assert_eq!(rf.lambda()[j], tau * lambda[j] + fin * (1.0 - tau));
                assert!(rf.lambda()[j] > lambda[j] && rf.lambda()[j] < 1.0);
            } else {
                assert_eq!(rf.sum_w()[j], sum_w[j]);
                assert_eq!(rf.n_data()[j], n_data[j]);
                assert_eq!(rf.lambda()[j], lambda[j]);
                assert_eq!(rf.beta0(), beta0);
            }
        }
        if w > 0.001 {
            checked_active += 1;
        } else {
            checked_idle += 1;
        }
    }
    assert!(
        checked_active > 20 && checked_idle > 20,
        "{checked_active} {checked_idle}"
    );
}

#[test]
fn creation_and_pruning_keep_counts_consistent() {
    let configs = [
        LwprConfig {
            w_prune: 0.4,
            ..cross_tuned()
        },
        LwprConfig {
            w_prune: 0.5,
            init_d: MatrixSpec::Scalar(200.0),
            ..LwprConfig::default()
        },
        LwprConfig {
            max_rfs: 20,
            ..cross_tuned()
        },
        LwprConfig {
            max_rfs: 20,
            pool_full: PoolFullPolicy::ReplaceWeakest,
            ..cross_tuned()
        },
    ];
    for (i, config) in configs.into_iter().enumerate() {
        let max_rfs = config.max_rfs;
        let policy = config.pool_full;
        let model = trained(config, 3000, i as u64);
        let stats = model.stats();
        let s = &stats.outputs[0];
        assert_eq!(s.rfs, model.num_rfs(0).unwrap());
        assert_eq!(s.rfs as u64, s.created - s.replaced - s.pruned, "{s:?}");
        assert!(s.rfs <= max_rfs);
        // the capacity is reported, never a silent limit
        assert_eq!(stats.capacity_reached, s.capacity_reached);
        assert_eq!(stats.capacity_misses, s.refused + s.replaced);
        match i {
            0 | 1 => {
                assert!(s.pruned > 0, "config {i}: {s:?}");
                assert!(!s.capacity_reached && stats.outputs_at_capacity().is_empty());
            }
            2 => {
                assert_eq!(s.rfs, max_rfs);
                assert!(s.refused > 0 && s.replaced == 0, "{s:?}");
                assert!(s.capacity_reached && stats.outputs_at_capacity() == [0]);
                assert_eq!(policy, PoolFullPolicy::Skip);
            }
            _ => {
                assert_eq!(s.rfs, max_rfs);
                assert!(s.replaced > 0 && s.refused == 0, "{s:?}");
                assert!(s.capacity_reached);
            }
        }
        // the flag survives saving and loading
        let copy = invdyn_lwpr::Lwpr::from_json(&model.to_json().unwrap()).unwrap();
        assert_eq!(copy.stats(), stats);
    }
}

#[test]
fn a_pool_that_fills_is_flagged_before_any_refusal() {
    // a training point per RF far apart: exactly max_rfs creations, none refused
    let config = LwprConfig {
        max_rfs: 3,
        ..LwprConfig::default()
    };
    let mut model = Lwpr::new(config, 1, 2).unwrap();
    for (i, x) in [0.0, 10.0].iter().enumerate() {
        model.update(&[*x], &[1.0, 2.0]).unwrap();
        assert!(!model.stats().capacity_reached, "after {} RFs", i + 1);
    }
    model.update(&[20.0], &[1.0, 2.0]).unwrap();
    let s = model.stats();
    assert!(s.capacity_reached && s.capacity_misses == 0, "{s:?}");
    assert_eq!(s.outputs_at_capacity(), [0, 1]);
    model.update(&[30.0], &[1.0, 2.0]).unwrap();
    let s = model.stats();
    assert_eq!((s.outputs[0].refused, s.capacity_misses), (1, 2));
    // a file written before the flag existed: the load derives it from the pool
    let mut v: serde_json::Value = serde_json::from_str(&model.to_json().unwrap()).unwrap();
    for o in v["outputs"].as_array_mut().unwrap() {
        o["stats"]
            .as_object_mut()
            .unwrap()
            .remove("capacity_reached");
    }
    let old = Lwpr::from_json(&v.to_string()).unwrap();
    assert!(old.stats().outputs.iter().all(|o| o.capacity_reached));
}

/// A 6-D function with structure in four directions, to exercise added projections.
fn six_d(x: &[f64]) -> f64 {
    (x[0] + x[1]).sin() + 0.5 * (x[2] - x[3]).powi(2) + 0.3 * x[4]
}

fn train_six_d(config: LwprConfig, n: usize) -> Lwpr {
    let mut model = Lwpr::new(config, 6, 1).unwrap();
    let mut rng = Rng::new(5);
    for _ in 0..n {
        let x: Vec<f64> = (0..6).map(|_| rng.range(-1.0, 1.0)).collect();
        model
            .update(&x, &[six_d(&x) + 0.05 * rng.normal()])
            .unwrap();
    }
    model
}

#[test]
fn projections_are_added_up_to_capacity() {
    let base = LwprConfig {
        init_d: MatrixSpec::Scalar(2.0),
        ..LwprConfig::default()
    };
    let model = train_six_d(base.clone(), 6000);
    let s = model.stats();
    assert!(s.outputs[0].projections_added > 0, "{s:?}");
    assert!(s.mean_projections[0] > 2.0);
    for k in 0..model.num_rfs(0).unwrap() {
        assert!(model.receptive_field(0, k).unwrap().n_projections() <= 6);
    }
    let capped = train_six_d(
        LwprConfig {
            max_projections: Some(2),
            ..base
        },
        6000,
    );
    let s = capped.stats();
    assert_eq!(s.max_projections, 2);
    assert_eq!(s.outputs[0].projections_added, 0);
    assert!(s.outputs[0].projections_refused > 0, "{s:?}");
}

#[test]
fn every_variant_learns_the_cross() {
    let variants = [
        (
            "full metric",
            LwprConfig {
                diag_only: false,
                ..cross_tuned()
            },
            0.06,
        ),
        (
            "meta",
            LwprConfig {
                meta: true,
                ..cross_tuned()
            },
            0.06,
        ),
        (
            "full metric + meta",
            LwprConfig {
                diag_only: false,
                meta: true,
                ..cross_tuned()
            },
            0.06,
        ),
        (
            "bisquare",
            LwprConfig {
                kernel: Kernel::Bisquare,
                ..cross_tuned()
            },
            0.08,
        ),
        (
            "no metric update",
            LwprConfig {
                update_d: false,
                ..cross_tuned()
            },
            0.08,
        ),
        (
            "normalised",
            LwprConfig {
                norm_in: NormSpec::List(vec![2.0, 0.5]),
                norm_out: NormSpec::Value(3.0),
                init_d: MatrixSpec::Diagonal(vec![200.0, 12.5]),
                ..cross_tuned()
            },
            0.06,
        ),
    ];
    for (name, config, limit) in variants {
        let (e, rfs) = cross_run(config, 5000, 1);
        eprintln!("{name}: nMSE {e:.4} with {rfs} RFs");
        assert!(e <= limit, "{name}: nMSE {e}");
    }
}

#[test]
fn normalisation_is_a_change_of_units() {
    // scaling inputs by norm_in and init_D accordingly gives the same model
    let plain = trained(cross_tuned(), 1500, 4);
    let mut scaled = Lwpr::new(
        LwprConfig {
            norm_in: NormSpec::Value(2.0),
            norm_out: NormSpec::Value(4.0),
            ..cross_tuned()
        },
        2,
        1,
    )
    .unwrap();
    let mut rng = Rng::new(4);
    for _ in 0..1500 {
        let x = [rng.range(-1.0, 1.0), rng.range(-1.0, 1.0)];
        let y = cross(x[0], x[1]) + 0.1 * rng.normal();
        scaled
            .update(&[2.0 * x[0], 2.0 * x[1]], &[4.0 * y])
            .unwrap();
    }
    let (mut a, mut b) = ([0.0], [0.0]);
    for (x, _) in cross_grid().iter().step_by(29) {
        plain.predict(x, &mut a).unwrap();
        scaled.predict(&[2.0 * x[0], 2.0 * x[1]], &mut b).unwrap();
        assert!((4.0 * a[0] - b[0]).abs() < 1e-9, "{} {}", a[0], b[0]);
    }
}

#[test]
fn jacobian_is_the_derivative_of_the_prediction() {
    for config in [
        cross_tuned(),
        LwprConfig {
            diag_only: false,
            ..cross_tuned()
        },
        LwprConfig {
            kernel: Kernel::Bisquare,
            norm_in: NormSpec::List(vec![0.5, 2.0]),
            ..cross_tuned()
        },
    ] {
        let model = trained(config, 2000, 11);
        let mut rng = Rng::new(12);
        let (mut y, mut jac) = ([0.0], [0.0; 2]);
        let (mut yp, mut ym) = ([0.0], [0.0]);
        for _ in 0..20 {
            let x = [rng.range(-0.9, 0.9), rng.range(-0.9, 0.9)];
            model.predict_jacobian(&x, &mut y, &mut jac).unwrap();
            let mut plain = [0.0];
            model.predict(&x, &mut plain).unwrap();
            assert!((plain[0] - y[0]).abs() < 1e-12);
            for k in 0..2 {
                let h = 1e-6;
                let (mut a, mut b) = (x, x);
                a[k] += h;
                b[k] -= h;
                model.predict(&a, &mut yp).unwrap();
                model.predict(&b, &mut ym).unwrap();
                let fd = (yp[0] - ym[0]) / (2.0 * h);
                assert!(
                    (jac[k] - fd).abs() < 1e-5 * (1.0 + fd.abs()),
                    "d/dx{k}: {} vs {fd}",
                    jac[k]
                );
            }
        }
    }
}

#[test]
fn confidence_and_activation() {
    let model = trained(cross_tuned(), 3000, 2);
    let (mut y, mut conf, mut w) = ([0.0], [0.0], [0.0]);
    model
        .predict_with_confidence(&[0.1, -0.2], &mut y, &mut conf, &mut w)
        .unwrap();
    let mut plain = [0.0];
    model.predict(&[0.1, -0.2], &mut plain).unwrap();
    assert!((plain[0] - y[0]).abs() < 1e-12);
    assert!(
        conf[0].is_finite() && conf[0] > 0.0 && conf[0] < 1.0,
        "{conf:?}"
    );
    assert!(w[0] > 0.2 && w[0] <= 1.0);
    // far outside the data: no RF, zero prediction, infinite bound, tiny activation
    model
        .predict_with_confidence(&[10.0, 10.0], &mut y, &mut conf, &mut w)
        .unwrap();
    assert_eq!(y[0], 0.0);
    assert!(conf[0].is_infinite());
    assert!(w[0] < 1e-6);
}

#[test]
fn bad_input_is_rejected_and_leaves_the_model_unchanged() {
    let mut model = trained(LwprConfig::default(), 300, 1);
    let before = model.to_json().unwrap();
    let bad_x = [
        [f64::NAN, 0.0],
        [0.0, f64::INFINITY],
        [f64::NEG_INFINITY, 1.0],
    ];
    for x in bad_x {
        assert!(matches!(
            model.update(&x, &[0.5]),
            Err(LwprError::NonFinite { name: "x", .. })
        ));
        assert!(model.predict(&x, &mut [0.0]).is_err());
        assert!(model.query(&x, &mut [0.0]).is_err());
        assert!(
            model
                .predict_jacobian(&x, &mut [0.0], &mut [0.0; 2])
                .is_err()
        );
    }
    for y in [f64::NAN, f64::INFINITY] {
        let e = model.update(&[0.1, 0.2], &[y]).unwrap_err();
        assert!(
            matches!(
                e,
                LwprError::NonFinite {
                    name: "y",
                    index: 0,
                    ..
                }
            ),
            "{e}"
        );
    }
    let e = model.update(&[0.1], &[0.5]).unwrap_err();
    assert!(
        matches!(
            e,
            LwprError::WrongLength {
                name: "x",
                got: 1,
                expected: 2
            }
        ),
        "{e}"
    );
    assert!(model.update(&[0.1, 0.2, 0.3], &[0.5]).is_err());
    assert!(model.update(&[0.1, 0.2], &[0.5, 0.1]).is_err());
    assert!(model.update(&[0.1, 0.2], &[]).is_err());
    assert!(model.predict(&[0.1, 0.2], &mut [0.0, 0.0]).is_err());
    assert!(
        model
            .predict_with_confidence(&[0.1, 0.2], &mut [0.0], &mut [], &mut [0.0])
            .is_err()
    );
    assert!(
        model
            .predict_jacobian(&[0.1, 0.2], &mut [0.0], &mut [0.0; 3])
            .is_err()
    );
    assert!(model.num_rfs(1).is_err());
    assert!(matches!(
        model.receptive_field(0, 10_000),
        Err(LwprError::NoSuchReceptiveField { index: 10_000, .. })
    ));
    assert!(matches!(
        model.num_rfs(1),
        Err(LwprError::NoSuchOutput { dim: 1, n_out: 1 })
    ));
    assert_eq!(
        model.to_json().unwrap(),
        before,
        "a rejected call changed the model"
    );
    // and the model still works
    assert!(model.update(&[0.1, 0.2], &[0.5]).is_ok());
}

#[test]
fn invalid_configurations_are_rejected() {
    let bad = [
        LwprConfig {
            max_rfs: 0,
            ..LwprConfig::default()
        },
        LwprConfig {
            w_gen: 0.0,
            ..LwprConfig::default()
        },
        LwprConfig {
            w_gen: 1.5,
            ..LwprConfig::default()
        },
        LwprConfig {
            init_lambda: 1.2,
            ..LwprConfig::default()
        },
        LwprConfig {
            init_d: MatrixSpec::Scalar(-1.0),
            ..LwprConfig::default()
        },
        LwprConfig {
            init_d: MatrixSpec::Diagonal(vec![1.0, 2.0, 3.0]),
            ..LwprConfig::default()
        },
        LwprConfig {
            init_d: MatrixSpec::Full(vec![vec![1.0, 0.5], vec![0.5, 1.0]]),
            ..LwprConfig::default()
        },
        LwprConfig {
            init_d: MatrixSpec::Full(vec![vec![1.0, 2.0], vec![2.0, 1.0]]),
            diag_only: false,
            ..LwprConfig::default()
        },
        LwprConfig {
            init_alpha: MatrixSpec::Scalar(0.0),
            ..LwprConfig::default()
        },
        LwprConfig {
            norm_in: NormSpec::List(vec![1.0]),
            ..LwprConfig::default()
        },
        LwprConfig {
            norm_out: NormSpec::Value(0.0),
            ..LwprConfig::default()
        },
        LwprConfig {
            max_projections: Some(0),
            ..LwprConfig::default()
        },
        LwprConfig {
            penalty: f64::NAN,
            ..LwprConfig::default()
        },
        LwprConfig::from_toml_str("norm_in = \"std\"").unwrap(),
    ];
    for config in bad {
        let e = Lwpr::new(config.clone(), 2, 1).unwrap_err();
        assert!(matches!(e, LwprError::InvalidConfig(_)), "{config:?}: {e}");
    }
    assert!(Lwpr::new(LwprConfig::default(), 0, 1).is_err());
    // a full, positive definite init_D with diag_only = false is fine
    let ok = LwprConfig {
        init_d: MatrixSpec::Full(vec![vec![30.0, 5.0], vec![5.0, 20.0]]),
        diag_only: false,
        ..LwprConfig::default()
    };
    assert!(Lwpr::new(ok, 2, 1).is_ok());
}

#[test]
fn predict_serves_several_threads() {
    fn send_sync<T: Send + Sync>() {}
    send_sync::<Lwpr>();
    let model = trained(cross_tuned(), 2000, 8);
    let grid = cross_grid();
    let serial: Vec<f64> = grid
        .iter()
        .map(|(x, _)| {
            let mut y = [0.0];
            model.predict(x, &mut y).unwrap();
            y[0]
        })
        .collect();
    let parallel: Vec<Vec<f64>> = std::thread::scope(|s| {
        let handles: Vec<_> = (0..4)
            .map(|_| {
                s.spawn(|| {
                    grid.iter()
                        .map(|(x, _)| {
                            let mut y = [0.0];
                            model.predict(x, &mut y).unwrap();
                            y[0]
                        })
                        .collect::<Vec<f64>>()
                })
            })
            .collect();
        handles.into_iter().map(|h| h.join().unwrap()).collect()
    });
    for p in parallel {
        assert_eq!(p, serial);
    }
    let truth: Vec<f64> = grid.iter().map(|g| g.1).collect();
    assert!(nmse(&serial, &truth) < 0.1);
}
