//! Every chapter-4 experiment runs in `--quick` mode; the orderings that are physics
//! rather than tuning hold; the same seed gives the same summary outside `timing`.

use invdyn::experiments::{RunOptions, run};

fn quick(name: &str) -> invdyn::experiments::Outcome {
    run(
        name,
        &RunOptions {
            quick: true,
            ..RunOptions::default()
        },
    )
    .unwrap()
}

fn cell(o: &invdyn::experiments::Outcome, row: &str, col: usize) -> f64 {
    o.table
        .rows
        .iter()
        .find(|r| r.label.starts_with(row))
        .unwrap()
        .ours[col]
        .unwrap()
}

#[test]
fn chapter_4_quick_runs_and_physics_orderings() {
    let s1 = quick("ch4-sim1");
    // CT with the exact model beats PD at both speeds.
    assert!(cell(&s1, "CT", 0) < cell(&s1, "PD", 0));
    assert!(cell(&s1, "CT", 2) < cell(&s1, "PD", 2));
    // Untrained LWPR predicts ~0 away from data: its controller is the PD one.
    assert!((cell(&s1, "LWPR Initial", 0) - cell(&s1, "PD", 0)).abs() < 0.05 * cell(&s1, "PD", 0));
    let s2 = quick("ch4-sim2");
    // CT with a payload error is worse than CT without, and worse with the larger payload.
    assert!(cell(&s2, "CT", 0) > cell(&s1, "CT", 0));
    assert!(cell(&s2, "CT", 2) > cell(&s2, "CT", 0));
    let s3 = quick("ch4-sim3");
    assert!(
        cell(&s3, "CT", 2) > cell(&s3, "CT", 0),
        "5 % error hurts CT more than 1 %"
    );
    let s4 = quick("ch4-sim4");
    assert!(cell(&s4, "CT", 0) < cell(&s4, "PD", 0));
    let g = quick("ch4-generalisation");
    // Ten conditions, without and with the confidence blend.
    assert_eq!(g.table.rows.len(), 20);
    assert!(
        g.table.rows[10..]
            .iter()
            .all(|r| r.label.ends_with(", blended"))
    );
    // Far from its training data LWPR supplies less of the torque than near it.
    assert!(cell(&g, "0.50 Hz", 2) < cell(&g, "0.25 Hz", 2));
    // Blended with the nominal model by its confidence, the feedforward supplies more
    // of the torque at the untrained speed, and tracks better.
    assert!(cell(&g, "0.50 Hz, blended", 2) > cell(&g, "0.50 Hz", 2));
    assert!(cell(&g, "0.50 Hz, blended", 0) < cell(&g, "0.50 Hz", 0));
    for o in [&s1, &s2, &s3, &s4, &g] {
        assert!(
            o.table.rows.iter().all(|r| r
                .ours
                .iter()
                .flatten()
                .all(|v| v.is_finite() && *v >= 0.0))
        );
        assert_eq!(o.summary["quick"], true);
    }
}

#[test]
fn same_seed_same_summary_outside_timing() {
    let strip = |mut v: serde_json::Value| {
        v.as_object_mut().unwrap().remove("timing");
        v
    };
    let a = strip(quick("ch4-sim2").summary);
    let b = strip(quick("ch4-sim2").summary);
    assert_eq!(a, b);
    assert!(run("no-such", &RunOptions::default()).is_err());
}

#[test]
fn out_dir_and_seeds() {
    let dir = tempfile::tempdir().unwrap();
    let o = run(
        "ch4-sim1",
        &RunOptions {
            quick: true,
            out: Some(dir.path().to_path_buf()),
            ..RunOptions::default()
        },
    )
    .unwrap();
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("summary.json")).unwrap())
            .unwrap();
    for key in ["experiment", "seed", "settings", "table", "ticks", "timing"] {
        assert!(summary.get(key).is_some(), "summary lacks {key}");
    }
    // Provenance: the version, and the commit where the build had one.
    assert_eq!(summary["invdyn"]["version"], env!("CARGO_PKG_VERSION"));
    assert_eq!(
        summary["invdyn"]["git_commit"].as_str(),
        option_env!("INVDYN_GIT_COMMIT")
    );
    // Per-run tick statistics, by run.
    let ticks = summary["ticks"].as_object().unwrap();
    assert!(ticks.len() >= 5, "{ticks:?}");
    assert!(ticks.values().all(|t| t["p99_us"].as_f64().is_some()));
    assert!(
        std::fs::read_to_string(dir.path().join("table.md"))
            .unwrap()
            .contains("Table 4.1")
    );
    let log = std::fs::read(o.log_path.unwrap()).unwrap();
    let n = mcap::MessageStream::new(&log).unwrap().count();
    assert!(n > 1000, "{n} messages");
    // One segment per run, in the table's order, on one time axis.
    let runs = segments(&log);
    let labels: Vec<&str> = runs.iter().map(|r| r["label"].as_str()).collect();
    assert_eq!(labels, ["PD slow", "PD fast", "CT slow", "CT fast", "LWPR"]);
    for (i, r) in runs.iter().enumerate() {
        assert_eq!(r["index"], i.to_string());
        let (start, end): (f64, f64) = (r["start_s"].parse().unwrap(), r["end_s"].parse().unwrap());
        assert!(end > start, "{r:?}");
        if i > 0 {
            assert_eq!(
                start.to_bits(),
                runs[i - 1]["end_s"].parse::<f64>().unwrap().to_bits()
            );
        }
    }
    // Written under temporary names and renamed: exactly the three outputs are left.
    let mut names: Vec<String> = std::fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    assert_eq!(names, ["run.mcap", "summary.json", "table.md"]);
    // Two seeds of the babbling experiment: mean +- sd in the table.
    let two = run(
        "ch4-sim4",
        &RunOptions {
            quick: true,
            seeds: 2,
            ..RunOptions::default()
        },
    )
    .unwrap();
    assert!(two.table.rows.iter().all(|r| r.sd.len() == r.ours.len()));
    assert_eq!(two.summary["seeds"].as_array().unwrap().len(), 2);
}

#[test]
fn chapter_5_quick_runs() {
    for name in ["ch5-full-prior", "ch5-gravity-prior"] {
        let o = quick(name);
        assert_eq!(
            o.table.rows.len(),
            14,
            "12 rows of the thesis' runs + 2 of LWPR (alt)"
        );
        assert!(
            o.table.rows.iter().all(|r| r
                .ours
                .iter()
                .flatten()
                .all(|v| v.is_finite() && *v >= 0.0))
        );
        // A GP initialised with the full prior starts far better than one with no
        // prior. (With the gravity prior alone, the babbling-initialised SOGP learns
        // the rest within its first cycle with or without it: 0.15 vs 0.14 deg average
        // in the full run, so the first cycle does not separate them.)
        if name == "ch5-full-prior" {
            assert!(
                cell(&o, "SOGP, Initial", 6) < 0.75 * cell(&o, "SOGP, no prior", 6),
                "{name}"
            );
        }
        // Per-run tick statistics: deterministic, and in wall time under `timing`.
        let ticks = o.summary["ticks"].as_object().unwrap();
        assert!(ticks.len() >= 9, "{name}: {} runs", ticks.len());
        for (run, t) in ticks {
            assert!(t["p99_us"].as_f64().unwrap() > 0.0, "{name} {run}: {t}");
            assert_eq!(t["overruns"], 0, "{name} {run}: {t}");
            assert!(o.summary["timing"]["ticks"][run]["p99_us"].is_number());
        }
        // Hyperparameters from motor babbling (thesis 5.3), and the tables say so.
        assert!(
            o.table
                .rows
                .iter()
                .filter(|r| r.label.starts_with("SOGP") || r.label.starts_with("SPGP"))
                .all(|r| r.label.contains("hyp. from babbling")),
            "{name}"
        );
        if name == "ch5-gravity-prior" {
            // Learning with hyperparameter steps every tick: the gravity-prior SOGP
            // improves on its first cycle and ends below computed torque with the
            // erroneous full model (thesis 5.3.2).
            let (first, last) = (cell(&o, "SOGP, Initial", 6), cell(&o, "SOGP, 150s (100", 6));
            assert!(last < first, "{first} -> {last}");
            assert!(last < cell(&o, "CT (erroneous", 6), "{last}");
        }
    }
}

#[test]
fn seeds_do_not_depend_on_the_pool_size() {
    use invdyn::experiments::pool::{available, with_pool_size};
    let strip = |mut v: serde_json::Value| {
        v.as_object_mut().unwrap().remove("timing");
        v
    };
    let three = || {
        run(
            "ch6-ff-vs-ct",
            &RunOptions {
                quick: true,
                seed: 5,
                seeds: 3,
                ..RunOptions::default()
            },
        )
        .unwrap()
    };
    // One thread for everything, and the whole machine (seeds and the two runs of each
    // seed in parallel): the same tables, the same summary.
    let serial = with_pool_size(1, three);
    let parallel = with_pool_size(available().max(2), three);
    assert_eq!(serial.table, parallel.table);
    assert_eq!(strip(serial.summary.clone()), strip(parallel.summary));
    assert_eq!(serial.summary["seeds"], serde_json::json!([5, 6, 7]));
    // The per-seed tables are kept, and the table's cells are their means.
    let per_seed = serial.summary["per_seed_tables"].as_array().unwrap();
    assert_eq!(per_seed.len(), 3);
    let mean: f64 = per_seed
        .iter()
        .map(|t| t["rows"][0]["ours"][0].as_f64().unwrap())
        .sum::<f64>()
        / 3.0;
    assert!((mean - serial.table.rows[0].ours[0].unwrap()).abs() < 1e-12);
    // More than MAX_SEEDS is refused before anything runs.
    let e = run(
        "ch6-ff-vs-ct",
        &RunOptions {
            seeds: invdyn::experiments::limits::MAX_SEEDS + 1,
            ..RunOptions::default()
        },
    )
    .unwrap_err();
    assert!(e.to_string().contains("MAX_SEEDS"), "{e}");
}

#[test]
fn every_shipped_definition_passes_the_checks() {
    use invdyn::experiments::{EXPERIMENTS, check};
    for e in EXPERIMENTS {
        for quick in [false, true] {
            let opts = RunOptions {
                quick,
                ..RunOptions::default()
            };
            if let Err(err) = check(e.config, &opts) {
                panic!("{} (quick: {quick}): {err}", e.name);
            }
        }
    }
    // One key out of range is enough to refuse a definition, before anything runs.
    let sim1 = EXPERIMENTS
        .iter()
        .find(|e| e.name == "ch4-sim1")
        .unwrap()
        .config;
    let bad = sim1.replace("lwpr_hz = 200.0", "lwpr_hz = 2000.0");
    assert_ne!(bad, sim1);
    let e = check(&bad, &RunOptions::default()).unwrap_err().to_string();
    assert!(
        e.contains("rates.lwpr_hz") && e.contains("MAX_RATE_HZ"),
        "{e}"
    );
    // Every definition names its kind; without one it is refused, naming the kinds.
    let e = check(&sim1.replace("kind = \"ch4\"", ""), &RunOptions::default())
        .unwrap_err()
        .to_string();
    assert!(e.contains("kind") && e.contains("prediction-time"), "{e}");
    // A chapter-5 file read as chapter 4's (or any kind's file under another kind) is
    // refused by the runner's own keys.
    let e = check(
        &sim1.replace("kind = \"ch4\"", "kind = \"ch5\""),
        &RunOptions::default(),
    )
    .unwrap_err()
    .to_string();
    assert!(e.contains("unknown field"), "{e}");
}

/// The `run` metadata records of an MCAP log, in file order.
fn segments(log: &[u8]) -> Vec<std::collections::BTreeMap<String, String>> {
    let summary = mcap::Summary::read(log).unwrap().unwrap();
    let mut records: Vec<_> = summary
        .metadata_indexes
        .iter()
        .map(|i| (i.offset, mcap::read::metadata(log, i).unwrap()))
        .filter(|(_, m)| m.name == "run")
        .collect();
    records.sort_by_key(|(offset, _)| *offset);
    records.into_iter().map(|(_, m)| m.metadata).collect()
}

/// The topics of an MCAP log.
fn topics(log: &[u8]) -> std::collections::BTreeSet<String> {
    mcap::MessageStream::new(log)
        .unwrap()
        .map(|m| m.unwrap().channel.topic.clone())
        .collect()
}

#[test]
fn every_kind_of_experiment_writes_a_segmented_log() {
    for (name, runs, own) in [
        ("ch6-pd", 3, None),
        ("ch5-prediction-time", 1, Some("/prediction_time")),
    ] {
        let dir = tempfile::tempdir().unwrap();
        let o = run(
            name,
            &RunOptions {
                quick: true,
                out: Some(dir.path().to_path_buf()),
                ..RunOptions::default()
            },
        )
        .unwrap();
        let log = std::fs::read(o.log_path.as_ref().unwrap()).unwrap();
        assert_eq!(segments(&log).len(), runs, "{name}");
        let t = topics(&log);
        for want in [
            "/desired",
            "/measured",
            "/command",
            "/prediction",
            "/latency",
            "/learner",
        ] {
            assert!(t.contains(want), "{name}: {t:?}");
        }
        assert!(t.iter().all(|t| !t.contains(' ')), "{name}: {t:?}");
        if let Some(own) = own {
            assert!(t.contains(own), "{name}: {t:?}");
        }
        assert_eq!(o.summary["log"], o.log_path.unwrap().display().to_string());
    }
}
