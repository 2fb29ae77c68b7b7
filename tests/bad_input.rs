//! The reproducers of issue 14 at the command line: definitions that used to abort on an
//! allocation, run for ever or be accepted with NaN rates; `--seeds` out of range; fit
//! configurations and data that panicked, aborted or printed `null` with exit 0; dynamics
//! rows that gave NaN with exit 0; failing runs that left a partial `run.mcap`. Each must
//! now fail cleanly: exit status 1 (2 for a value clap refuses), never 101 (a panic) or
//! a signal, a message naming the key or row, and no output file afterwards.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn invdyn(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_invdyn"))
        .args(args)
        .output()
        .expect("the invdyn binary runs")
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// A clean failure with exit status `code` whose message names every needle.
fn fails(o: &Output, code: i32, needles: &[&str]) -> String {
    let err = stderr(o);
    // `code()` is None when a signal (SIGABRT of a failed allocation) ended the process.
    assert_eq!(
        o.status.code(),
        Some(code),
        "exit status {}; stderr: {err}",
        o.status
    );
    assert!(!err.contains("panicked"), "stderr: {err}");
    assert!(err.contains("error"), "stderr: {err}");
    for n in needles {
        assert!(err.contains(n), "stderr lacks `{n}`: {err}");
    }
    err
}

/// The files in `dir` (none if it does not exist).
fn files(dir: &Path) -> Vec<String> {
    match std::fs::read_dir(dir) {
        Ok(d) => d
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect(),
        Err(_) => Vec::new(),
    }
}

fn shipped(name: &str) -> &'static str {
    invdyn::experiments::EXPERIMENTS
        .iter()
        .find(|e| e.name == name)
        .unwrap()
        .config
}

/// Replaces the line starting with `key =` in a shipped definition.
fn edited(name: &str, key: &str, value: &str) -> String {
    let mut found = false;
    let text: Vec<String> = shipped(name)
        .lines()
        .map(|l| {
            if l.split('=').next().map(str::trim) == Some(key) {
                found = true;
                format!("{key} = {value}")
            } else {
                l.to_string()
            }
        })
        .collect();
    assert!(found, "{name} has no key {key}");
    text.join("\n")
}

/// Runs `invdyn run NAME --quick --config <text> --out <dir>/out` and returns the output
/// and the out folder.
fn run_edited(dir: &Path, name: &str, text: &str) -> (Output, PathBuf) {
    let cfg = dir.join(format!("{name}.toml"));
    std::fs::write(&cfg, text).unwrap();
    let out = dir.join("out");
    let o = invdyn(&[
        "run",
        name,
        "--quick",
        "--config",
        cfg.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    (o, out)
}

#[test]
fn definitions_are_checked_whole_before_anything_runs() {
    let dir = tempfile::tempdir().unwrap();
    let t0 = std::time::Instant::now();
    for (name, key, value, needles) in [
        // Aborted allocating a trajectory of 1e12 samples.
        (
            "ch6-ff-vs-ct",
            "period",
            "1e9",
            &["`trajectory.period`", "MAX_TRAJECTORY_S"][..],
        ),
        // Ran for ever.
        (
            "ch4-sim1",
            "extra",
            "1e9",
            &["`durations.extra`", "MAX_SIMULATED_TICKS"][..],
        ),
        (
            "ch4-sim1",
            "train",
            "[1e9, 2e9]",
            &["`durations.train[0]`", "MAX_SIMULATED_TICKS"][..],
        ),
        (
            "ch4-sim1",
            "train",
            "[1e9, 1e9]",
            &["`durations.train`"][..],
        ),
        // Failed only after the PD stage had been simulated (and logged).
        ("ch4-sim1", "train", "[]", &["`durations.train`"][..]),
        // Accepted: "LWPR at NaN Hz".
        (
            "ch6-ff-vs-ct",
            "lwpr_hz",
            "nan",
            &["`rates.lwpr_hz`", "MAX_RATE_HZ"][..],
        ),
        ("ch6-init", "hyper_hz", "0.0", &["`rates.hyper_hz`"][..]),
        ("ch5-full-prior", "gp_hz", "inf", &["`rates.gp_hz`"][..]),
        ("ch4-sim2", "lwpr_hz", "-5.0", &["`rates.lwpr_hz`"][..]),
        (
            "ch6-fast",
            "cycles",
            "1000000000000",
            &["cycles", "MAX_SIMULATED_TICKS"][..],
        ),
        (
            "ch6-init",
            "capacity",
            "100000",
            &["`gp.capacity`", "MAX_GP_CAPACITY"][..],
        ),
        ("ch5-full-prior", "train", "nan", &["`durations.train`"][..]),
        (
            "ch5-gravity-prior",
            "points",
            "0",
            &["`babbling.points`", "MAX_BABBLING_POINTS"][..],
        ),
        (
            "ch5-gravity-prior",
            "hyper_init",
            "\"offline\"",
            &["hyper_init"][..],
        ),
        (
            "ch5-full-prior",
            "quick_divisor",
            "0.5",
            &["`quick_divisor`"][..],
        ),
        (
            "ch4-sim1",
            "k_c",
            "[1e-9, 2.09]",
            &["`trajectory.k_c[0]`"][..],
        ),
        (
            "ch5-prediction-time",
            "checkpoints",
            "[2000, 9223372036854775807]",
            &["`measure.checkpoints`", "MAX_TRAINING_POINTS"][..],
        ),
        (
            "ch5-prediction-time",
            "queries",
            "100000",
            &["`measure.queries`"][..],
        ),
        (
            "ch4-generalisation",
            "scale",
            "[1.0, nan, 1.0, 0.1, 0.1, 0.1]",
            &["`blend.scale[1]`"][..],
        ),
        (
            "ch4-generalisation",
            "scale",
            "[1.0]",
            &["`blend.scale` has 1 values"][..],
        ),
    ] {
        let (o, out) = run_edited(dir.path(), name, &edited(name, key, value));
        fails(&o, 1, needles);
        assert!(
            files(&out).is_empty() && !out.exists(),
            "{name} {key}: left {:?}",
            files(&out)
        );
    }
    // Nothing was simulated: all of them were refused at once (a quick ch4-sim1 alone
    // simulates for many seconds).
    assert!(t0.elapsed().as_secs() < 60, "{:?}", t0.elapsed());
}

#[test]
fn a_run_failing_after_its_log_was_opened_leaves_no_file() {
    let dir = tempfile::tempdir().unwrap();
    // The out folder exists already (with an unrelated file): it is kept, and gets
    // nothing new.
    let out = dir.path().join("out");
    std::fs::create_dir_all(&out).unwrap();
    std::fs::write(out.join("keep.txt"), "x").unwrap();
    // The figure-8's start is out of reach: found by the IK after the MCAP log is open.
    let text = edited("ch4-sim1", "start", "[5.0, 5.0, 5.0]");
    let (o, out) = run_edited(dir.path(), "ch4-sim1", &text);
    fails(&o, 1, &["trajectory.start"]);
    assert_eq!(files(&out), vec!["keep.txt".to_string()]);
}

#[test]
fn seeds_out_of_range_are_usage_errors() {
    for k in ["0", "1000", "101", "many"] {
        let o = invdyn(&["run", "ch6-ff-vs-ct", "--quick", "--seeds", k]);
        fails(&o, 2, &["--seeds", "MAX_SEEDS"]);
    }
}

/// The "cross" function of the LWPR paper on 400 training and 50 test rows.
fn fit_files(dir: &Path) -> (PathBuf, PathBuf) {
    let f = |a: f64, b: f64| (-10.0 * a * a).exp().max((-50.0 * b * b).exp());
    let mut s = 7u64;
    let mut uni = || {
        s = s
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        2.0 * ((s >> 11) as f64 / (1u64 << 53) as f64) - 1.0
    };
    let mut write = |name: &str, rows: usize| {
        let mut t = String::from("x1,x2,y\n");
        for _ in 0..rows {
            let (a, b) = (uni(), uni());
            t.push_str(&format!("{a},{b},{}\n", f(a, b)));
        }
        let p = dir.join(name);
        std::fs::write(&p, t).unwrap();
        p
    };
    (write("train.csv", 400), write("test.csv", 50))
}

fn fit(model: &str, train: &Path, test: &Path, extra: &[&str]) -> Output {
    let mut args = vec![
        "fit",
        "--model",
        model,
        "--train",
        train.to_str().unwrap(),
        "--test",
        test.to_str().unwrap(),
    ];
    args.extend_from_slice(extra);
    invdyn(&args)
}

#[test]
fn fit_configurations_are_checked_before_training() {
    let dir = tempfile::tempdir().unwrap();
    let (train, test) = fit_files(dir.path());
    let save = dir.path().join("model.json");
    let cfg = dir.path().join("c.toml");
    let cases: &[(&str, &str, &[&str])] = &[
        // "capacity overflow" panic
        ("lwpr", "max_rfs = 18446744073709551615\n", &["max_rfs"]),
        // "memory allocation of 80000000000 bytes failed", abort
        (
            "sogp",
            "capacity = 100000\n",
            &["capacity", "400 training rows"],
        ),
        (
            "spgp",
            "capacity = 100000\n",
            &["capacity", "400 training rows"],
        ),
        (
            "gpr",
            "capacity = 100000\n",
            &["capacity", "400 training rows"],
        ),
        ("sogp", "capacity = 18446744073709551615\n", &["capacity"]),
        // index out of bounds in the SOGP crate
        (
            "sogp",
            "window = 18446744073709551615\n",
            &["window", "MAX_GP_WINDOW"],
        ),
        ("spgp", "window = 18446744073709551615\n", &["window"]),
        ("gpr", "window = 18446744073709551615\n", &["window"]),
        // all-NaN report, and a saved model with 2,211 nulls
        ("lwpr", "norm_out = 1e-320\n", &["norm_out"]),
        ("sogp", "norm_out = [1e-320]\n", &["norm_out"]),
        ("gpr", "capacity = 50\nbogus_key = 1\n", &["bogus_key"]),
    ];
    for (model, text, needles) in cases {
        std::fs::write(&cfg, text).unwrap();
        let o = fit(
            model,
            &train,
            &test,
            &[
                "--config",
                cfg.to_str().unwrap(),
                "--save",
                save.to_str().unwrap(),
                "--json",
            ],
        );
        fails(&o, 1, needles);
        assert!(o.stdout.is_empty(), "{model} {text}: printed a report");
        assert!(!save.exists(), "{model} {text}: saved a model");
    }
    let o = fit("lwpr", &train, &test, &["--epochs", "18446744073709551615"]);
    fails(&o, 1, &["--epochs", "MAX_UPDATES"]);
    // Only the inputs are left in the folder.
    let mut left = files(dir.path());
    left.sort();
    assert_eq!(left, ["c.toml", "test.csv", "train.csv"]);
}

#[test]
fn fit_never_reports_a_non_finite_score() {
    let dir = tempfile::tempdir().unwrap();
    let (train, test) = fit_files(dir.path());
    let save = dir.path().join("model.json");
    // One training target of 1e200 printed `"mse": null` with exit 0.
    let text = std::fs::read_to_string(&train).unwrap();
    let mut lines: Vec<String> = text.lines().map(String::from).collect();
    lines[5] = "0.1,0.2,1e200".into();
    let huge = dir.path().join("huge.csv");
    std::fs::write(&huge, lines.join("\n")).unwrap();
    for model in ["lwpr", "sogp", "spgp", "gpr", "linear"] {
        let o = fit(
            model,
            &huge,
            &test,
            &["--json", "--save", save.to_str().unwrap()],
        );
        let err = fails(&o, 1, &[]);
        assert!(
            err.contains("`y`") && (err.contains("row 5") || err.contains("y[0]")),
            "{model}: {err}"
        );
        assert!(o.stdout.is_empty() && !save.exists(), "{model}");
    }
    // A constant test column has no nMSE: an error naming the target, not NaN.
    let flat = dir.path().join("flat.csv");
    std::fs::write(&flat, "x1,x2,y\n0.1,0.2,1.0\n0.3,0.4,1.0\n-0.5,0.6,1.0\n").unwrap();
    let o = fit("linear", &train, &flat, &["--json"]);
    fails(&o, 1, &["target `y`", "constant"]);
    assert!(o.stdout.is_empty());
    // A good fit saves its model atomically: the file and nothing else.
    let o = fit(
        "linear",
        &train,
        &test,
        &["--json", "--save", save.to_str().unwrap()],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let mut left = files(dir.path());
    left.sort();
    assert_eq!(
        left,
        [
            "flat.csv",
            "huge.csv",
            "model.json",
            "test.csv",
            "train.csv"
        ]
    );
}

#[test]
fn dynamics_never_writes_a_non_finite_value() {
    let dir = tempfile::tempdir().unwrap();
    let header: Vec<String> = ["q", "qd", "qdd"]
        .iter()
        .flat_map(|p| (1..=6).map(move |i| format!("{p}{i}")))
        .collect();
    let zeros = vec!["0"; 18].join(",");
    let mut big = vec!["0"; 18];
    big[6] = "1e200"; // qd1
    let input = dir.path().join("states.csv");
    std::fs::write(
        &input,
        format!("{}\n{zeros}\n{}\n", header.join(","), big.join(",")),
    )
    .unwrap();
    let output = dir.path().join("tau.csv");
    for quantity in ["tau", "tau-full"] {
        let o = invdyn(&[
            "dynamics",
            "--robot",
            "puma560",
            "--input",
            input.to_str().unwrap(),
            "--quantity",
            quantity,
            "--output",
            output.to_str().unwrap(),
        ]);
        fails(&o, 1, &["row 2", "line 3"]);
        assert!(!output.exists(), "{quantity}: wrote {}", output.display());
    }
    // A robot file with a link mass of 1e308.
    let toml = std::fs::read_to_string(format!(
        "{}/crates/dynamics/models/puma560.toml",
        env!("CARGO_MANIFEST_DIR")
    ))
    .unwrap();
    let heavy = toml.replacen("mass = 17.4", "mass = 1e308", 1);
    assert_ne!(heavy, toml);
    let robot = dir.path().join("heavy.toml");
    std::fs::write(&robot, heavy).unwrap();
    let o = invdyn(&[
        "dynamics",
        "--robot",
        robot.to_str().unwrap(),
        "--input",
        input.to_str().unwrap(),
        "--quantity",
        "gravity",
        "--output",
        output.to_str().unwrap(),
    ]);
    fails(&o, 1, &["mass"]);
    assert!(!output.exists());
    let mut left = files(dir.path());
    left.sort();
    assert_eq!(left, ["heavy.toml", "states.csv"]);
}

/// The most threads the process has had, polled from `/proc` while it runs.
#[cfg(target_os = "linux")]
fn peak_threads(args: &[&str]) -> (Output, usize) {
    let mut child = Command::new(env!("CARGO_BIN_EXE_invdyn"))
        .args(args)
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let status = format!("/proc/{}/status", child.id());
    let mut peak = 0;
    loop {
        if let Ok(text) = std::fs::read_to_string(&status)
            && let Some(n) = text
                .lines()
                .find_map(|l| l.strip_prefix("Threads:"))
                .and_then(|v| v.trim().parse::<usize>().ok())
        {
            peak = peak.max(n);
        }
        if child.try_wait().unwrap().is_some() {
            break;
        }
        std::thread::sleep(std::time::Duration::from_millis(2));
    }
    (child.wait_with_output().unwrap(), peak)
}

#[cfg(target_os = "linux")]
#[test]
fn seeds_run_on_at_most_the_available_cores() {
    // Six seeds of two parallel runs each: one thread per run was 12 threads and more.
    let (o, peak) = peak_threads(&["run", "ch6-ff-vs-ct", "--quick", "--seeds", "6"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let cores = std::thread::available_parallelism().unwrap().get();
    assert!(
        peak >= 1 && peak <= cores,
        "{peak} threads on {cores} cores"
    );
}

#[test]
fn a_definition_runs_only_as_the_experiment_it_names_and_alone_with_config() {
    let dir = tempfile::tempdir().unwrap();
    let cfg = dir.path().join("sim1.toml");
    std::fs::write(&cfg, shipped("ch4-sim1")).unwrap();
    let path = cfg.to_str().unwrap();
    // Asked for one experiment, given another's file: refused before anything runs.
    let o = invdyn(&["run", "ch4-sim2", "--quick", "--config", path]);
    fails(
        &o,
        1,
        &["defines the experiment `ch4-sim1`, not `ch4-sim2`"],
    );
    assert!(o.stdout.is_empty());
    // `--config FILE` alone runs the file's experiment.
    let o = invdyn(&["run", "--quick", "--config", path]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(String::from_utf8_lossy(&o.stdout).contains("Table 4.1"));
    assert!(stderr(&o).contains("running ch4-sim1"));
    // A file without a name, and no name nor file at all: clear errors.
    std::fs::write(&cfg, "kind = \"ch6\"\n").unwrap();
    fails(
        &invdyn(&["run", "--config", path]),
        1,
        &["no top-level `name`"],
    );
    let o = invdyn(&["run"]);
    assert_eq!(o.status.code(), Some(2), "a usage error");
}
