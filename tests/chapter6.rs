//! Chapter 6 (CRS A460 under voltage control) and the claims report: every experiment
//! runs in `--quick` mode, the orderings that are physics rather than tuning hold, the
//! per-cycle curves reach the summary and the MCAP log, the same seed gives the same
//! summary outside `timing`, and bad definitions are refused with a clear error.

use invdyn::experiments::{Outcome, RunOptions, run};

fn quick(name: &str) -> Outcome {
    run(
        name,
        &RunOptions {
            quick: true,
            ..RunOptions::default()
        },
    )
    .unwrap()
}

fn cell(o: &Outcome, row: &str, col: usize) -> f64 {
    o.table
        .rows
        .iter()
        .find(|r| r.label.starts_with(row))
        .unwrap_or_else(|| panic!("no row {row}"))
        .ours[col]
        .unwrap()
}

fn finite(o: &Outcome) {
    for r in &o.table.rows {
        for v in r.ours.iter().flatten() {
            assert!(v.is_finite() && *v >= 0.0, "{}: {v}", r.label);
        }
    }
}

#[test]
fn ff_vs_ct_and_pd() {
    let t = quick("ch6-ff-vs-ct");
    finite(&t);
    assert_eq!(t.table.rows.len(), 2);
    assert_eq!(t.table.columns.len(), 4);
    let pd = quick("ch6-pd");
    finite(&pd);
    // PD has no gravity compensation: its z error dwarfs the RBD-initialised learners'.
    assert!(cell(&pd, "PD", 2) > 3.0 * cell(&pd, "LWPR RBD Initial", 2));
    assert!(cell(&pd, "PD", 2) > 3.0 * cell(&pd, "SOGP RBD Initial", 2));
    // Paths of the first and last cycle, and the desired path, for Figures 6.6-6.7.
    let s = &pd.summary["signals"];
    for k in [
        "path/desired",
        "path/LWPR RBD initial",
        "path/LWPR RBD final",
        "path/PD initial",
    ] {
        let p = s[k].as_array().unwrap_or_else(|| panic!("no signal {k}"));
        assert_eq!(p.len(), 800, "{k}: every 10th sample of 8 s");
        assert_eq!(p[0].as_array().unwrap().len(), 3);
    }
    // The desired path is the figure-8 of (6.1): x in [-0.57, -0.37], z = 0.29.
    let d = s["path/desired"].as_array().unwrap();
    for p in d {
        let p: Vec<f64> = p
            .as_array()
            .unwrap()
            .iter()
            .map(|v| v.as_f64().unwrap())
            .collect();
        assert!((-0.5701..=-0.3699).contains(&p[0]) && (p[2] - 0.29).abs() < 1e-6);
    }
}

#[test]
fn initialisation_learns_and_writes_cycles() {
    let dir = tempfile::tempdir().unwrap();
    let o = run(
        "ch6-init",
        &RunOptions {
            quick: true,
            out: Some(dir.path().to_path_buf()),
            ..RunOptions::default()
        },
    )
    .unwrap();
    finite(&o);
    // 12 rows of the thesis, FF, and 4 of the blended babbling-initialised learners.
    assert_eq!(o.table.rows.len(), 17);
    // Where babbling did not reach, the blended LWPR hands over to the model instead of
    // predicting ~0: it starts better than LWPR alone.
    assert!(cell(&o, "LWPR MB blended Initial", 3) < cell(&o, "LWPR MB Initial", 3));
    assert!(o.table.rows[13..].iter().all(|r| r.thesis == vec![None; 4]));
    // The thesis' numbers stand beside ours.
    assert_eq!(o.table.rows[0].thesis[3], Some(8.39));
    // Per-run tick statistics, deterministic and (under `timing`) in wall time.
    let ticks = o.summary["ticks"].as_object().unwrap();
    assert!(!ticks.is_empty());
    for (run, t) in ticks {
        assert!(t["p50_us"].as_f64().unwrap() > 0.0, "{run}: {t}");
        assert!(
            o.summary["timing"]["ticks"][run]["max_us"].is_number(),
            "{run}"
        );
    }
    for l in ["LWPR", "SOGP"] {
        // Learning from the plant improves on the erroneous prior within a few cycles.
        assert!(
            cell(&o, &format!("{l} RBD Final"), 3) < cell(&o, &format!("{l} RBD Initial"), 3),
            "{l}"
        );
        // The gravity vector alone starts worse than the whole model.
        assert!(
            cell(&o, &format!("{l} Grav Initial"), 3) > cell(&o, &format!("{l} RBD Initial"), 3)
        );
    }
    assert!(o.summary["babbling_points"].as_u64().unwrap() > 1000);
    let cycles = o.summary["signals"]["cycles/SOGP MB"].as_array().unwrap();
    assert_eq!(cycles.len(), 5, "50 cycles / quick divisor 10");
    assert_eq!(cycles[0].as_array().unwrap().len(), 3, "per joint");
    // The same curves in the MCAP log.
    let log = std::fs::read(o.log_path.unwrap()).unwrap();
    let msgs: Vec<_> = mcap::MessageStream::new(&log)
        .unwrap()
        .map(|m| m.unwrap())
        .collect();
    let per_run = msgs
        .iter()
        .filter(|m| m.channel.topic == "/cycles/SOGP_MB")
        .count();
    assert_eq!(per_run, 5);
}

#[test]
fn payload_hurts_the_fixed_model_and_removal_is_a_phase() {
    let o = quick("ch6-payload");
    finite(&o);
    // The controllers' model is too light: an unknown payload adds to its error.
    assert!(cell(&o, "FF 1.6 kg", 3) > cell(&o, "FF 0 kg", 3));
    assert!(cell(&o, "LWPR 80% Initial", 2) > cell(&o, "LWPR No Load Initial", 2));
    assert!(o.table.rows.iter().any(|r| r.label.contains("removed")));
    let s = &o.summary["settling_cycles"];
    assert!(s["LWPR"]["after_removal"].as_u64().is_some());
    // 1.6 kg phase then the unloaded phase: twice the cycles.
    assert_eq!(
        o.summary["signals"]["cycles/LWPR 1.6 kg then removed"]
            .as_array()
            .unwrap()
            .len(),
        10
    );
}

#[test]
fn fast_trajectory_and_determinism() {
    let strip = |mut v: serde_json::Value| {
        v.as_object_mut().unwrap().remove("timing");
        v
    };
    let a = quick("ch6-fast");
    finite(&a);
    assert_eq!(a.table.rows.len(), 9);
    // Gravity-only initialisation lacks the velocity terms the fast cycle needs.
    assert!(cell(&a, "LWPR Grav Initial", 3) > cell(&a, "LWPR RBD Initial", 3));
    let dir = tempfile::tempdir().unwrap();
    let b = run(
        "ch6-fast",
        &RunOptions {
            quick: true,
            out: Some(dir.path().to_path_buf()),
            ..RunOptions::default()
        },
    )
    .unwrap();
    let mut sb = strip(b.summary);
    sb.as_object_mut().unwrap().remove("log");
    let mut sa = strip(a.summary);
    sa.as_object_mut().unwrap().remove("log");
    assert_eq!(sa, sb);
    // The log stamps every cycle with its end: 5 slow cycles of 8 s, then 5 fast of 5 s.
    let log = std::fs::read(b.log_path.unwrap()).unwrap();
    let ends: Vec<f64> = mcap::MessageStream::new(&log)
        .unwrap()
        .map(|m| m.unwrap())
        .filter(|m| m.channel.topic == "/cycles/LWPR_RBD")
        .map(|m| m.log_time as f64 * 1e-9)
        .collect();
    let want: Vec<f64> = (1..=5)
        .map(|k| 8.0 * k as f64)
        .chain((1..=5).map(|k| 40.0 + 5.0 * k as f64))
        .collect();
    assert_eq!(ends.len(), want.len());
    for (e, w) in ends.iter().zip(&want) {
        assert!((e - w).abs() < 1e-6, "cycle ends {ends:?}");
    }
}

#[test]
fn claims_report_evaluates_every_claim() {
    let o = quick("thesis-claims");
    let claims = o.summary["claims"].as_array().unwrap();
    assert!(claims.len() >= 20, "{} claims", claims.len());
    for c in claims {
        assert!(
            c["reproduced"].is_boolean(),
            "claim {} was not evaluated: {}",
            c["id"],
            c["evidence"]
        );
        assert!(!c["evidence"].as_str().unwrap().is_empty());
    }
    // Verdicts are 0 or 1 against the thesis' 1.
    for r in &o.table.rows {
        assert_eq!(r.thesis, vec![Some(1.0)]);
    }
    // The list of claims not reproduced is computed from the verdicts, and claims about
    // our own additions are reported apart, never counted with the thesis'.
    let failed: Vec<&str> = claims
        .iter()
        .filter(|c| c["reproduced"] == false)
        .map(|c| c["id"].as_str().unwrap())
        .collect();
    let listed: Vec<&str> = o.summary["not_reproduced"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_str().unwrap())
        .collect();
    assert_eq!(listed, failed);
    let unjudged: Vec<&str> = claims
        .iter()
        .filter(|c| c["reproduced"].is_null())
        .map(|c| c["id"].as_str().unwrap())
        .collect();
    assert_eq!(o.summary["not_evaluated"], serde_json::json!(unjudged));
    // Every claim carries the thesis' words, and Simulation III is judged.
    assert!(
        claims
            .iter()
            .all(|c| !c["words"].as_str().unwrap().is_empty())
    );
    assert!(claims.iter().any(|c| c["id"] == "4.6"));
    assert_eq!(
        o.summary["reproduced"].as_u64().unwrap() as usize,
        claims.iter().filter(|c| c["reproduced"] == true).count()
    );
    let own = o.summary["own_claims"].as_array().unwrap();
    assert!(own.iter().any(|c| c["id"] == "5.4b"), "{own:?}");
    assert!(
        claims
            .iter()
            .all(|c| c["id"] != "5.4b" && c["thesis"] == true)
    );
}

#[test]
fn bad_definitions_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let base = invdyn::experiments::EXPERIMENTS
        .iter()
        .find(|e| e.name == "ch6-init")
        .unwrap()
        .config;
    let ch5 = invdyn::experiments::EXPERIMENTS
        .iter()
        .find(|e| e.name == "ch5-full-prior")
        .unwrap()
        .config;
    for (edit, expect) in [
        (
            base.replace("table = \"init\"", "table = \"nope\""),
            "table `nope`",
        ),
        (
            base.replace("quick_divisor = 10.0", "quick_divisor = 0.5"),
            "quick_divisor",
        ),
        (
            base.replace("robot = \"crs_a460\"", "robot = \"no_such_robot\""),
            "no_such_robot",
        ),
        (format!("{base}\nunknown_key = 1\n"), "unknown_key"),
        (
            "kind = \"claims\"\nname = \"c\"\nexperiments = [\"nope\"]\n".to_string(),
            "`nope`",
        ),
        (base.replace("error = -0.15", "error = nan"), "model.error"),
        (
            base.replace(
                "ik_seed = [0.0, 1.0122909661567112, 1.2217304763960306]",
                "ik_seed = [0.0]",
            ),
            "q_seed",
        ),
        (
            base.replace("shape = \"as-printed\"", "shape = \"circle\""),
            "circle",
        ),
        (
            ch5.replace("norm_in = \"std\"", "norm_in = \"std\"\nnorm_out = \"std\""),
            "norm_out",
        ),
        (
            base.replace("scale = [0.5, 0.5, 0.5]", "scale = [0.5, 0.5]"),
            "`blend.scale` has 2 values",
        ),
        (
            base.replace("scale = [0.5, 0.5, 0.5]", "scale = [0.5, 0.0, 0.5]"),
            "`blend.scale[1]`",
        ),
    ] {
        let p = dir.path().join("bad.toml");
        std::fs::write(&p, &edit).unwrap();
        // Each file is run as the experiment it names (a mismatch is its own error).
        let name = invdyn::experiments::definition_name(&edit).unwrap();
        let e = run(
            &name,
            &RunOptions {
                quick: true,
                config: Some(p),
                ..RunOptions::default()
            },
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains(expect), "{e} should mention {expect}");
    }
}

#[test]
fn lissajous_shape_reaches_the_runs() {
    let dir = tempfile::tempdir().unwrap();
    let shipped = |name: &str| {
        invdyn::experiments::EXPERIMENTS
            .iter()
            .find(|e| e.name == name)
            .unwrap()
            .config
    };
    let first = |o: &Outcome| -> Vec<f64> {
        o.summary["signals"]["path/desired"][0]
            .as_array()
            .unwrap()
            .iter()
            .map(|v| v.as_f64().unwrap())
            .collect()
    };
    let with = |name: &str, text: String| {
        let p = dir.path().join(format!("{name}.toml"));
        std::fs::write(&p, text).unwrap();
        run(
            name,
            &RunOptions {
                quick: true,
                config: Some(p),
                ..RunOptions::default()
            },
        )
        .unwrap()
    };
    // Chapter 6: the eight starts at its crossing (-0.47, 0, 0.29); as printed, the arch
    // starts at its apex (-0.47, 0.2, 0.29).
    let eight = with(
        "ch6-pd",
        shipped("ch6-pd").replace("shape = \"as-printed\"", "shape = \"lissajous\""),
    );
    let p = first(&eight);
    assert!((p[0] + 0.47).abs() < 1e-6 && p[1].abs() < 1e-6 && (p[2] - 0.29).abs() < 1e-6);
    let arch = quick("ch6-pd");
    assert!((first(&arch)[1] - 0.2).abs() < 1e-6);
    // Chapter 4: the same key in [trajectory] moves the start down by l8/2.
    let c4 = shipped("ch4-sim1");
    let eight4 = with(
        "ch4-sim1",
        c4.replace("shape = \"as-printed\"", "shape = \"lissajous\""),
    );
    let arch4 = quick("ch4-sim1");
    let dy = first(&arch4)[1] - first(&eight4)[1];
    assert!(dy > 0.05, "start moved by {dy}");
}
