//! `ch5-prediction-time` (thesis Figure 5.8) in `--quick` mode: the table's shape, every
//! time finite and positive, model sizes growing (LWPR) or bounded by `M = 35` (the GPs),
//! the same summary for the same seed outside the wall-clock parts (`timing`, `signals`),
//! and clear errors for bad definitions.

use invdyn::experiments::{ExperimentError, Outcome, RunOptions, ch5_timing, run};
use serde_json::Value;

const SHIPPED: &str = include_str!("../experiments/ch5-prediction-time.toml");

fn quick() -> Outcome {
    run(
        "ch5-prediction-time",
        &RunOptions {
            quick: true,
            ..RunOptions::default()
        },
    )
    .expect("the quick run succeeds")
}

fn numbers(v: &Value) -> Vec<f64> {
    v.as_array()
        .expect("an array")
        .iter()
        .map(|x| x.as_f64().expect("a number"))
        .collect()
}

/// The summary without its wall-clock parts.
fn deterministic(mut v: Value) -> Value {
    let o = v.as_object_mut().expect("an object");
    o.remove("timing");
    o.remove("signals");
    v
}

#[test]
fn quick_run_shape_sizes_and_determinism() {
    let a = quick();
    let points = [500.0, 1000.0, 1500.0, 2000.0, 2500.0, 3000.0, 3500.0];
    let labels = ["0.5k", "1k", "1.5k", "2k", "2.5k", "3k", "3.5k"];

    // The printed table: one row per learner, one column per checkpoint, times in us.
    let t = &a.table;
    assert_eq!(
        t.caption,
        "Figure 5.8: time of one prediction (us) vs training points processed"
    );
    assert_eq!(t.columns, labels);
    let rows: Vec<&str> = t.rows.iter().map(|r| r.label.as_str()).collect();
    assert_eq!(rows, ["LWPR", "SPGP", "SOGP"]);
    for r in &t.rows {
        assert_eq!(r.ours.len(), labels.len());
        assert!(
            r.thesis.iter().all(Option::is_none),
            "the thesis has only a plot"
        );
        for v in &r.ours {
            let v = v.expect("every cell is measured");
            assert!(v.is_finite() && v > 0.0, "{}: {v}", r.label);
        }
    }
    // (The thesis has only a plot: no ordering of its numbers to check.)

    // Wall-clock figures: the same table under `timing`, and the signals for plots.
    let s = &a.summary;
    assert_eq!(s["experiment"], "ch5-prediction-time");
    assert_eq!(s["quick"], true);
    assert_eq!(s["timing"]["table"], serde_json::to_value(t).unwrap());
    assert!(s["timing"]["wall_s"].as_f64().unwrap() > 0.0);
    assert_eq!(s["timing"]["claims"].as_array().unwrap().len(), 4);
    let sig = &s["signals"];
    assert_eq!(numbers(&sig["prediction_time/points"]), points);
    for r in &t.rows {
        let v = numbers(&sig[format!("prediction_time/{}", r.label)]);
        let ours: Vec<f64> = r.ours.iter().map(|x| x.unwrap()).collect();
        assert_eq!(v, ours);
    }

    // Deterministic sizes: LWPR grows, the GPs fill up to M and stay there.
    let sizes = &s["table"]["rows"];
    let row = |prefix: &str| -> Vec<f64> {
        let r = sizes
            .as_array()
            .unwrap()
            .iter()
            .find(|r| r["label"].as_str().unwrap().starts_with(prefix))
            .unwrap_or_else(|| panic!("a row `{prefix}`"));
        numbers(&r["ours"])
    };
    let rfs = row("LWPR receptive fields");
    assert!(rfs[0] > 0.0 && rfs.last() > rfs.first(), "{rfs:?}");
    for prefix in ["SPGP pseudo-inputs", "SOGP basis vectors"] {
        let m = row(prefix);
        assert!(m.windows(2).all(|w| w[1] >= w[0]), "{prefix}: {m:?}");
        assert!(
            m.iter().all(|&v| (1.0..=35.0).contains(&v)),
            "{prefix}: {m:?}"
        );
    }
    // Every learner learns: its held-out error at the last checkpoint is below its
    // first; the GPs, initialised with the prior, end below the prior alone.
    let prior = row("prior alone held-out nMSE");
    for prefix in [
        "LWPR held-out nMSE",
        "SPGP held-out nMSE",
        "SOGP held-out nMSE",
    ] {
        let e = row(prefix);
        assert!(
            e.iter().all(|v| v.is_finite() && *v >= 0.0),
            "{prefix}: {e:?}"
        );
        assert!(e.last() < e.first(), "{prefix}: {e:?}");
        if !prefix.starts_with("LWPR") {
            assert!(
                e.last().unwrap() < prior.last().unwrap(),
                "{prefix}: {e:?} vs prior {prior:?}"
            );
        }
    }
    let checkpoints = s["checkpoints"].as_array().unwrap();
    assert_eq!(checkpoints.len(), points.len());
    for c in checkpoints {
        for v in numbers(&c["spgp"]["pseudo_inputs"])
            .into_iter()
            .chain(numbers(&c["sogp"]["basis_vectors"]))
        {
            assert!(v <= 35.0, "{c}");
        }
    }

    // Same seed: the same summary once the wall-clock parts are removed.
    let b = quick();
    assert_ne!(deterministic(a.summary.clone()), Value::Null);
    assert_eq!(deterministic(a.summary), deterministic(b.summary));
}

fn config_error(text: &str) -> String {
    match ch5_timing::run(text, &RunOptions::default()) {
        Err(ExperimentError::Config(m)) => m,
        Err(e) => panic!("not a config error: {e}"),
        Ok(_) => panic!("accepted a bad definition:\n{text}"),
    }
}

fn edited(key: &str, value: &str) -> String {
    SHIPPED
        .lines()
        .map(|l| {
            if l.split('=').next().map(str::trim) == Some(key) {
                format!("{key} = {value}")
            } else {
                l.to_string()
            }
        })
        .collect::<Vec<_>>()
        .join("\n")
}

#[test]
fn bad_definitions_are_errors() {
    let unknown = format!("bogus = 1\n{SHIPPED}");
    assert!(config_error(&unknown).contains("bogus"));
    assert!(config_error(&edited("checkpoints", "[4000, 2000]")).contains("checkpoints"));
    assert!(config_error(&edited("checkpoints", "[]")).contains("checkpoints"));
    assert!(config_error(&edited("sample_hz", "300.0")).contains("sample_hz"));
    assert!(config_error(&edited("prior", "\"half\"")).contains("prior"));
    assert!(config_error(&edited("queries", "0")).contains("queries"));
    assert!(config_error(&edited("rounds", "0")).contains("rounds"));
    assert!(config_error(&edited("centre_q", "[0.0, 0.2]")).contains("centre_q"));
    assert!(config_error(&edited("quick_divisor", "0.5")).contains("quick_divisor"));
    let lwpr = format!("{SHIPPED}\nno_such_lwpr_key = 1\n");
    assert!(config_error(&lwpr).contains("lwpr"));
    // The checkpoints must survive `--quick`.
    let collide = edited("checkpoints", "[2000, 2001]");
    assert!(
        matches!(
            ch5_timing::run(
                &collide,
                &RunOptions {
                    quick: true,
                    ..RunOptions::default()
                }
            ),
            Err(ExperimentError::Config(m)) if m.contains("quick_divisor")
        ),
        "colliding quick checkpoints are refused"
    );

    // Through the harness: an edited copy given as `--config` (dispatched by `kind`).
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("bad.toml");
    std::fs::write(&path, edited("capacity", "0")).unwrap();
    let r = run(
        "ch5-prediction-time",
        &RunOptions {
            config: Some(path),
            ..RunOptions::default()
        },
    );
    assert!(
        matches!(&r, Err(ExperimentError::Config(m)) if m.contains("capacity")),
        "{:?}",
        r.err()
    );
}
