//! Monte Carlo sweeps: the definition's checks, the samplers' properties, rows that do
//! not depend on the pool or the order, resuming from the journal, and the physics the
//! axes must show (model error and payload hurt computed torque).

use std::path::Path;

use invdyn::experiments::sweep::run::{SweepOptions, run};
use invdyn::experiments::sweep::table::ResultTable;
use invdyn::experiments::sweep::{SWEEPS, SweepPlan};

/// A small chapter-4 sweep over `axes` (TOML text of `[[axis]]` tables).
fn ch4_sweep(head: &str, axes: &str) -> String {
    format!("kind = \"sweep\"\nname = \"t\"\nbase = \"ch4-sim3\"\n{head}\n{axes}")
}

fn prepare_err(text: &str) -> String {
    match SweepPlan::prepare(text, None, true) {
        Ok(_) => panic!("accepted:\n{text}"),
        Err(e) => e.to_string(),
    }
}

const MASS: &str = "[[axis]]\nname = \"mass\"\ntarget = \"plant.masses\"\nuniform = [-0.1, 0.1]\n";

#[test]
fn definitions_are_checked_before_anything_runs() {
    let ok = "controllers = [\"PD\", \"CT\"]\nsamples = 4";
    for (head, axes, want) in [
        (
            ok,
            "[[axis]]\nname = \"m\"\ntarget = \"plant.masses\"\n",
            "needs one of",
        ),
        (
            ok,
            "[[axis]]\nname = \"m\"\ntarget = \"plant.masses\"\nuniform = [0.0, 1.0]\ngrid = [1.0]\n",
            "more than one",
        ),
        (
            ok,
            "[[axis]]\nname = \"m\"\ntarget = \"plant.masses\"\nuniform = [-1.5, 0.0]\n",
            "errors must be > -1",
        ),
        (
            ok,
            "[[axis]]\nname = \"m\"\ntarget = \"plant.mass\"\nuniform = [0.0, 0.1]\n",
            "plant.<group>",
        ),
        (
            ok,
            "[[axis]]\nname = \"p\"\ntarget = \"payload.mass\"\nuniform = [-1.0, 1.0]\n",
            ">= 0 kg",
        ),
        (
            ok,
            "[[axis]]\nname = \"sample\"\ntarget = \"trajectory.speed\"\nuniform = [0.9, 1.1]\n",
            "reserved",
        ),
        (
            "controllers = [\"PD\", \"SOGP RBD\"]\nsamples = 4",
            MASS,
            "offers PD, FF, CT, ACT, LWPR",
        ),
        ("controllers = [\"PD\"]", MASS, "needs `samples`"),
        (
            "controllers = [\"PD\"]\nsampler = \"grid\"\nsamples = 3",
            MASS,
            "leave out `samples`",
        ),
        (
            "controllers = [\"PD\"]\nsampler = \"grid\"",
            MASS,
            "every axis to be a grid",
        ),
        (
            ok,
            "[[axis]]\nname = \"d\"\ntarget = \"lwpr.no_such_key\"\ngrid = [1.0]\n",
            "no_such_key",
        ),
        (
            ok,
            "[[axis]]\nname = \"w\"\ntarget = \"gains.omega\"\nuniform = [-5.0, 20.0]\n",
            "axis `w` at -5",
        ),
        (
            "controllers = [\"PD\"]\nsamples = 4\ncolour = 1",
            MASS,
            "unknown field `colour`",
        ),
    ] {
        let msg = prepare_err(&ch4_sweep(head, axes));
        assert!(msg.contains(want), "want {want:?} in: {msg}");
    }
    let msg = prepare_err(
        "kind = \"sweep\"\nname = \"t\"\nbase = \"ch5-full-prior\"\ncontrollers = [\"PD\"]\nsamples = 1",
    );
    assert!(msg.contains("`ch4` or `ch6`"), "{msg}");
    let msg = prepare_err(
        "kind = \"sweep\"\nname = \"t\"\nbase = \"nowhere.toml\"\ncontrollers = [\"PD\"]\nsamples = 1",
    );
    assert!(
        msg.contains("neither a shipped experiment nor a file"),
        "{msg}"
    );
    // A sweep is not an experiment of `invdyn run`.
    let e = invdyn::experiments::check(SWEEPS[0].config, &Default::default()).unwrap_err();
    assert!(e.to_string().contains("invdyn sweep"), "{e}");
}

#[test]
fn latin_hypercube_uses_every_stratum_once_and_grids_enumerate_the_product() {
    let n = 40;
    let text = ch4_sweep(
        &format!("controllers = [\"PD\"]\nsampler = \"latin-hypercube\"\nsamples = {n}\nseed = 7"),
        "[[axis]]\nname = \"speed\"\ntarget = \"trajectory.speed\"\nuniform = [0.8, 1.2]\n[[axis]]\nname = \"mass\"\ntarget = \"plant.masses\"\nnormal = [0.0, 0.05]\n",
    );
    let plan = SweepPlan::prepare(&text, None, false).unwrap();
    assert_eq!(plan.samples.len(), n);
    // Column 0: speed, uniform on [0.8, 1.2]: one value in each of the n strata.
    let mut strata: Vec<usize> = plan
        .samples
        .iter()
        .map(|s| (((s.values[0] - 0.8) / 0.4) * n as f64) as usize)
        .collect();
    strata.sort_unstable();
    assert_eq!(strata, (0..n).collect::<Vec<_>>());
    // Normal columns: within 4 sd, both signs.
    for s in &plan.samples {
        assert!(s.values[1..].iter().all(|v| v.abs() <= 0.2 + 1e-12));
    }
    assert!(plan.samples.iter().any(|s| s.values[1] < 0.0));
    assert!(plan.samples.iter().any(|s| s.values[1] > 0.0));
    // The same definition gives the same samples; another seed others.
    let again = SweepPlan::prepare(&text, None, false).unwrap();
    assert_eq!(plan.samples, again.samples);
    let other = SweepPlan::prepare(&text.replace("seed = 7", "seed = 8"), None, false).unwrap();
    assert_ne!(plan.samples[0].values, other.samples[0].values);
    // Seeds: seed + index.
    assert_eq!(plan.samples[3].seed, 10);

    let grid = ch4_sweep(
        "controllers = [\"PD\"]\nsampler = \"grid\"\nrepeats = 2",
        "[[axis]]\nname = \"speed\"\ntarget = \"trajectory.speed\"\ngrid = [0.9, 1.0, 1.1]\n[[axis]]\nname = \"p\"\ntarget = \"payload.mass\"\ngrid = [0.0, 0.5]\n",
    );
    let plan = SweepPlan::prepare(&grid, None, false).unwrap();
    let got: Vec<Vec<f64>> = plan.samples.iter().map(|s| s.values.clone()).collect();
    let mut want = Vec::new();
    for _ in 0..2 {
        for s in [0.9, 1.0, 1.1] {
            for p in [0.0, 0.5] {
                want.push(vec![s, p]);
            }
        }
    }
    assert_eq!(got, want);
}

fn text_col(t: &ResultTable, name: &str) -> Vec<String> {
    t.column(name).unwrap().as_text().unwrap().to_vec()
}

#[test]
fn rows_do_not_depend_on_pool_or_order_and_axes_act_on_the_plant() {
    // A grid over the mass error of every link (one value) and the payload.
    let text = ch4_sweep(
        "controllers = [\"PD\", \"CT\"]\nsampler = \"grid\"",
        "[[axis]]\nname = \"mass\"\ntarget = \"plant.masses\"\nper_joint = false\ngrid = [0.0, 0.3]\n[[axis]]\nname = \"payload\"\ntarget = \"payload.mass\"\ngrid = [0.0, 2.0]\n",
    );
    let plan = SweepPlan::prepare(&text, None, true).unwrap();
    assert_eq!(plan.columns(), vec!["mass", "payload"]);
    let (serial, _) = plan.run_samples(&[0, 1, 2, 3], 1, &|_, _| {}).unwrap();
    let (a, _) = plan.run_samples(&[3, 1], 2, &|_, _| {}).unwrap();
    let (b, _) = plan.run_samples(&[0, 2], 2, &|_, _| {}).unwrap();
    let mut split: Vec<_> = a.into_iter().chain(b).collect();
    split.sort_by_key(|r| (r.sample, r.controller.clone()));
    let mut serial_sorted = serial.clone();
    serial_sorted.sort_by_key(|r| (r.sample, r.controller.clone()));
    assert_eq!(serial_sorted, split);
    assert!(serial.iter().all(|r| r.status == "ok"), "{serial:?}");
    // CT knows the nominal model: a wrong mass and an unknown payload both cost it
    // accuracy; the nominal sample is CT's best.
    let ct = |s: usize| {
        serial
            .iter()
            .find(|r| r.sample == s && r.controller == "CT")
            .unwrap()
            .metrics[0]
            .unwrap()
    };
    // Samples: (0, 0), (0, 2 kg), (+30 %, 0), (+30 %, 2 kg).
    assert!(
        ct(0) < ct(1) && ct(0) < ct(2) && ct(0) < ct(3),
        "{serial:?}"
    );
    // Every metric is present and finite for PD and CT.
    for r in &serial {
        for (i, m) in r.metrics.iter().enumerate() {
            if i < 10 {
                assert!(m.is_some_and(f64::is_finite), "{r:?}");
            }
        }
    }
}

#[test]
fn an_interrupted_sweep_resumes_from_its_journal() {
    let dir = tempdir("resume");
    let text = ch4_sweep(
        "controllers = [\"PD\", \"CT\"]\nsamples = 3\nseed = 3",
        "[[axis]]\nname = \"speed\"\ntarget = \"trajectory.speed\"\nuniform = [0.9, 1.1]\n",
    );
    let plan = SweepPlan::prepare(&text, None, true).unwrap();
    let opts = SweepOptions {
        quick: true,
        out: Some(dir.clone()),
        csv: true,
        ..SweepOptions::default()
    };
    let first = run(&plan, &opts).unwrap();
    assert_eq!(first.ran, 3);
    assert_eq!(first.rows.len(), 6);
    assert_eq!(
        text_col(&first.rows, "controller"),
        ["PD", "CT", "PD", "CT", "PD", "CT"]
    );
    let from_file = ResultTable::read_parquet(&dir.join("rows.parquet")).unwrap();
    assert_eq!(from_file, first.rows);
    assert!(dir.join("rows.csv").is_file() && dir.join("summary.md").is_file());
    // Interrupt: keep sample 0's rows and one row of sample 1, then a torn line.
    let journal = dir.join("journal.jsonl");
    let lines: Vec<String> = std::fs::read_to_string(&journal)
        .unwrap()
        .lines()
        .map(String::from)
        .collect();
    assert_eq!(lines.len(), 6);
    std::fs::write(
        &journal,
        format!(
            "{}\n{}\n{}\n{{\"sample\": 2, \"contr",
            lines[0], lines[1], lines[2]
        ),
    )
    .unwrap();
    let second = run(&plan, &opts).unwrap();
    // Sample 0 came from the journal; samples 1 (half done) and 2 ran again.
    assert_eq!(second.ran, 2);
    assert_eq!(second.rows, first.rows);
    // Done: nothing runs.
    let third = run(&plan, &opts).unwrap();
    assert_eq!(third.ran, 0);
    assert_eq!(third.rows, first.rows);
    // Another definition into the same folder is refused, unless fresh.
    let other = SweepPlan::prepare(&text.replace("seed = 3", "seed = 4"), None, true).unwrap();
    let e = run(&other, &opts).err().expect("refused").to_string();
    assert!(e.contains("another sweep"), "{e}");
    let fresh = run(
        &other,
        &SweepOptions {
            fresh: true,
            ..opts.clone()
        },
    )
    .unwrap();
    assert_eq!(fresh.ran, 3);
    let seeds = fresh
        .rows
        .column("seed")
        .unwrap()
        .as_int()
        .unwrap()
        .to_vec();
    assert_eq!(seeds, [4, 4, 5, 5, 6, 6]);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn shipped_sweeps_are_valid() {
    for s in SWEEPS {
        let plan =
            SweepPlan::prepare(s.config, None, true).unwrap_or_else(|e| panic!("{}: {e}", s.name));
        assert_eq!(plan.sweep.file.name, s.name);
        let full = SweepPlan::prepare(s.config, None, false).unwrap();
        assert!(full.samples.len() > plan.samples.len(), "{}", s.name);
    }
}

fn tempdir(what: &str) -> std::path::PathBuf {
    let d = std::env::temp_dir().join(format!("invdyn-sweep-{what}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    assert!(!Path::new(&d).exists());
    d
}

#[test]
fn the_cli_runs_a_sweep_file_and_refuses_bad_ones() {
    let dir = tempdir("cli");
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("s.toml");
    std::fs::write(
        &file,
        ch4_sweep(
            "controllers = [\"PD\", \"CT\"]\nsamples = 2",
            "[[axis]]\nname = \"payload\"\ntarget = \"payload.mass\"\nuniform = [0.0, 1.0]\n",
        ),
    )
    .unwrap();
    let out = dir.join("out");
    let bin = env!("CARGO_BIN_EXE_invdyn");
    let r = std::process::Command::new(bin)
        .args(["sweep", file.to_str().unwrap(), "--quick", "--csv", "--out"])
        .arg(&out)
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&r.stdout);
    assert!(
        r.status.success(),
        "{stdout}\n{}",
        String::from_utf8_lossy(&r.stderr)
    );
    assert!(
        stdout.contains("| all |") && stdout.contains("| PD | CT |"),
        "{stdout}"
    );
    for f in [
        "rows.parquet",
        "rows.csv",
        "summary.md",
        "summary.json",
        "sweep.toml",
    ] {
        assert!(out.join(f).is_file(), "{f}");
    }
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["rows"], 4);
    assert_eq!(summary["failed"], 0);
    // A bad definition: exit status 1, the key named, nothing written.
    std::fs::write(&file, ch4_sweep("controllers = [\"PD\"]\nsamples = 0", "")).unwrap();
    let bad_out = dir.join("bad");
    let r = std::process::Command::new(bin)
        .args(["sweep", file.to_str().unwrap(), "--out"])
        .arg(&bad_out)
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&r.stderr);
    assert_eq!(r.status.code(), Some(1), "{stderr}");
    assert!(stderr.contains("`samples` = 0"), "{stderr}");
    assert!(!bad_out.exists());
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_faster_chapter_6_figure_8_still_closes_every_cycle() {
    // T_c = 8 s / 1.3 is not a whole number of ticks: the period is rounded to whole
    // milliseconds, or the tabulated figure-8 would jump at every wrap and FF's error
    // (steady from cycle to cycle without learning) would leap after the first cycle.
    let text = "kind = \"sweep\"\nname = \"t\"\nbase = \"ch6-payload\"\ncontrollers = [\"FF\"]\nsampler = \"grid\"\n[[axis]]\nname = \"speed\"\ntarget = \"trajectory.speed\"\ngrid = [1.3]\n[metrics]\ncurves = true\n";
    let plan = SweepPlan::prepare(text, None, true).unwrap();
    let (rows, curves) = plan.run_samples(&[0], 1, &|_, _| {}).unwrap();
    assert_eq!(rows[0].status, "ok");
    assert!(curves.len() >= 2, "{curves:?}");
    let first = curves[0].joint_deg;
    for c in &curves[1..] {
        assert!(c.joint_deg < 1.5 * first, "{curves:?}");
    }
    // The cycles end on whole ticks of the rounded period.
    let period = curves[0].end_s.unwrap();
    assert!(
        ((period / 1e-3).round() * 1e-3 - period).abs() < 1e-9,
        "{period}"
    );
    assert!((period - 8.0 / 1.3).abs() < 1e-3, "{period}");
}
