//! End-to-end tests of `invdyn fit`.

use std::path::Path;
use std::process::Command;

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_invdyn"))
}

/// The "cross" function of the LWPR paper.
fn cross(a: f64, b: f64) -> f64 {
    (-10.0 * a * a)
        .exp()
        .max((-50.0 * b * b).exp())
        .max(1.25 * (-5.0 * (a * a + b * b)).exp())
}

/// Writes a noisy training set and the noise-free 41 x 41 test grid.
fn write_data(dir: &Path, n: usize) -> (std::path::PathBuf, std::path::PathBuf) {
    let mut s = 12345u64;
    let mut uni = || {
        s = s
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (s >> 11) as f64 / (1u64 << 53) as f64
    };
    let mut train = String::from("x1,x2,y\n");
    for _ in 0..n {
        let (a, b) = (uni() * 2.0 - 1.0, uni() * 2.0 - 1.0);
        // Gaussian noise sd 0.1 by Box-Muller
        let (u1, u2) = (1.0 - uni(), uni());
        let noise = 0.1 * (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos();
        train.push_str(&format!("{a},{b},{}\n", cross(a, b) + noise));
    }
    let mut test = String::from("x1,x2,y\n");
    for i in 0..41 {
        for j in 0..41 {
            let (a, b) = (-1.0 + 0.05 * i as f64, -1.0 + 0.05 * j as f64);
            test.push_str(&format!("{a},{b},{}\n", cross(a, b)));
        }
    }
    let (tr, te) = (dir.join("train.csv"), dir.join("test.csv"));
    std::fs::write(&tr, train).unwrap();
    std::fs::write(&te, test).unwrap();
    (tr, te)
}

#[test]
fn lwpr_learns_the_cross_function() {
    let dir = tempfile::tempdir().unwrap();
    let (train, test) = write_data(dir.path(), 5000);
    let saved = dir.path().join("model.json");
    let out = bin()
        .args(["fit", "--model", "lwpr", "--train"])
        .arg(&train)
        .arg("--test")
        .arg(&test)
        .arg("--json")
        .arg("--save")
        .arg(&saved)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    for key in [
        "model",
        "targets",
        "mean_nmse",
        "train_s",
        "update_us",
        "predict_us",
        "size",
    ] {
        assert!(v.get(key).is_some(), "missing key {key}");
    }
    assert_eq!(v["model"], "lwpr");
    assert_eq!(v["targets"][0]["name"], "y");
    // the default capacity is not reached here, and nothing is warned about
    assert_eq!(v["capacity_reached"], false);
    assert_eq!(v["warnings"], serde_json::json!([]));
    assert!(!String::from_utf8_lossy(&out.stderr).contains("warning"));
    let nmse = v["mean_nmse"].as_f64().unwrap();
    // The reference library reaches 0.086 here with its defaults.
    assert!(nmse < 0.12, "nMSE {nmse}");
    // The saved model loads and predicts.
    let model = invdyn::lwpr::Lwpr::load(&saved).unwrap();
    let mut y = [0.0];
    model.predict(&[0.0, 0.0], &mut y).unwrap();
    assert!(
        (y[0] - 1.25).abs() < 0.3,
        "cross(0, 0) = 1.25, model says {}",
        y[0]
    );
    // A config with reference names and "std" normalisation; two epochs.
    let cfg = dir.path().join("lwpr.toml");
    std::fs::write(
        &cfg,
        "init_D = 50.0\ninit_alpha = 250.0\nw_gen = 0.2\nnorm_in = \"std\"\n",
    )
    .unwrap();
    let out = bin()
        .args([
            "fit", "--model", "lwpr", "--epochs", "2", "--seed", "3", "--train",
        ])
        .arg(&train)
        .arg("--test")
        .arg(&test)
        .arg("--config")
        .arg(&cfg)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = String::from_utf8(out.stdout).unwrap();
    assert!(
        text.contains("mean") && text.contains("10000 updates"),
        "{text}"
    );
}

#[test]
fn a_full_lwpr_pool_is_reported() {
    // issue 15: 500 RFs per output used to be a silent limit
    let dir = tempfile::tempdir().unwrap();
    let (train, test) = write_data(dir.path(), 3000);
    let cfg = dir.path().join("small.toml");
    std::fs::write(&cfg, "init_D = 50.0\nw_gen = 0.2\nmax_rfs = 8\n").unwrap();
    for json in [true, false] {
        let mut cmd = bin();
        cmd.args(["fit", "--model", "lwpr", "--train"])
            .arg(&train)
            .arg("--test")
            .arg(&test)
            .arg("--config")
            .arg(&cfg);
        if json {
            cmd.arg("--json");
        }
        let out = cmd.output().unwrap();
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(
            err.contains("warning: lwpr: the receptive-field capacity max_rfs = 8 was reached for 1 of 1 target(s) (y)")
                && err.contains("refused")
                && err.contains("Raise `max_rfs`")
                && err.contains("bytes per output"),
            "{err}"
        );
        let stdout = String::from_utf8(out.stdout).unwrap();
        if json {
            let v: serde_json::Value = serde_json::from_str(&stdout).unwrap();
            assert_eq!(v["capacity_reached"], true);
            assert_eq!(v["size"]["per_output"][0], 8);
            assert!(v["warnings"][0].as_str().unwrap().contains("max_rfs = 8"));
        } else {
            assert!(stdout.contains("capacity reached: yes"), "{stdout}");
        }
    }
    // learners without a capacity that training fills say nothing about it
    let out = bin()
        .args(["fit", "--model", "linear", "--json", "--train"])
        .arg(&train)
        .arg("--test")
        .arg(&test)
        .output()
        .unwrap();
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert!(v.get("capacity_reached").is_none(), "{v}");
}

#[test]
fn bad_input_is_a_clear_error() {
    let dir = tempfile::tempdir().unwrap();
    let (train, test) = write_data(dir.path(), 50);
    let run = |extra: &[&str], train: &Path, test: &Path| {
        let out = bin()
            .args(["fit", "--model", "lwpr", "--train"])
            .arg(train)
            .arg("--test")
            .arg(test)
            .args(extra)
            .output()
            .unwrap();
        (
            out.status.success(),
            String::from_utf8_lossy(&out.stderr).to_string(),
        )
    };
    let (ok, err) = run(&["--targets", "z"], &train, &test);
    assert!(!ok && err.contains("target column `z`"), "{err}");
    let bad = dir.path().join("bad.csv");
    std::fs::write(&bad, "x1,x2,y\n0.1,0.2,0.3\n0.1,NaN,0.3\n").unwrap();
    let (ok, err) = run(&[], &bad, &test);
    assert!(
        !ok && err.contains("row 2, column `x2`") && err.contains("not finite"),
        "{err}"
    );
    std::fs::write(&bad, "x1,x2,y\n0.1,abc,0.3\n").unwrap();
    let (ok, err) = run(&[], &bad, &test);
    assert!(!ok && err.contains("not a number"), "{err}");
    std::fs::write(&bad, "x1,y\n0.1,0.3\n").unwrap();
    let (ok, err) = run(&[], &train, &bad);
    assert!(!ok && err.contains("column `x2` is missing"), "{err}");
    let cfg = dir.path().join("bad.toml");
    std::fs::write(&cfg, "init_DD = 3\n").unwrap();
    let (ok, err) = run(&["--config", cfg.to_str().unwrap()], &train, &test);
    assert!(!ok && err.contains("init_DD"), "{err}");
    let (ok, err) = run(&["--epochs", "0"], &train, &test);
    assert!(!ok && err.contains("epochs"), "{err}");
}

#[test]
fn gaussian_processes_and_the_linear_baseline() {
    let dir = tempfile::tempdir().unwrap();
    let (train, test) = write_data(dir.path(), 300);
    // Measured on this data: gpr 0.047, spgp 0.088, sogp (35 basis vectors) 0.38,
    // linear 1.01.
    for (model, worst) in [
        ("gpr", 0.08),
        ("spgp", 0.15),
        ("sogp", 0.6),
        ("linear", 1.1),
    ] {
        let saved = dir.path().join(format!("{model}.json"));
        let out = bin()
            .args(["fit", "--model", model, "--json", "--train"])
            .arg(&train)
            .arg("--test")
            .arg(&test)
            .arg("--save")
            .arg(&saved)
            .output()
            .unwrap();
        assert!(
            out.status.success(),
            "{model}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
        let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
        assert_eq!(v["model"], model);
        let nmse = v["mean_nmse"].as_f64().unwrap();
        eprintln!("{model}: nMSE {nmse}");
        assert!(nmse < worst, "{model}: nMSE {nmse} >= {worst}");
        assert!(v["size"]["per_output"][0].as_u64().unwrap() > 0);
        assert!(saved.exists());
    }
    // The GP learners beat the linear baseline on this nonlinear function.
    let run = |m: &str| {
        let out = bin()
            .args(["fit", "--model", m, "--json", "--train"])
            .arg(&train)
            .arg("--test")
            .arg(&test)
            .output()
            .unwrap();
        serde_json::from_slice::<serde_json::Value>(&out.stdout).unwrap()["mean_nmse"]
            .as_f64()
            .unwrap()
    };
    assert!(run("sogp") < 0.5 * run("linear"));
    // A bad GP config key is reported by name.
    let cfg = dir.path().join("gp.toml");
    std::fs::write(&cfg, "capacity = 20\nlenghtscales = [1.0]\n").unwrap();
    let out = bin()
        .args(["fit", "--model", "sogp", "--train"])
        .arg(&train)
        .arg("--test")
        .arg(&test)
        .arg("--config")
        .arg(&cfg)
        .output()
        .unwrap();
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("lenghtscales"));
}

/// A model whose one weight is given: for the checks of `FitModel::save`.
struct Fake(f64);

impl invdyn::fit::FitModel for Fake {
    fn name(&self) -> &'static str {
        "fake"
    }
    fn update(&mut self, _: &[f64], _: &[f64]) -> Result<(), invdyn::fit::FitError> {
        Ok(())
    }
    fn predict(&mut self, _: &[f64], y: &mut [f64]) -> Result<(), invdyn::fit::FitError> {
        y.fill(self.0);
        Ok(())
    }
    fn size(&self) -> serde_json::Value {
        serde_json::json!({ "per_output": [1] })
    }
    fn to_json(&self) -> Result<String, invdyn::fit::FitError> {
        Ok(serde_json::json!({ "weights": [self.0] }).to_string())
    }
    fn first_non_finite(&self) -> Option<(String, f64)> {
        #[derive(serde::Serialize)]
        struct W {
            weights: Vec<f64>,
        }
        invdyn::fit::finite::first_non_finite(&W {
            weights: vec![self.0],
        })
    }
}

#[test]
fn save_refuses_a_non_finite_model_and_writes_atomically() {
    use invdyn::fit::FitModel;
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("model.json");
    // Saved over an older file: that file is kept whole when the new model is refused.
    std::fs::write(&path, "old").unwrap();
    for bad in [f64::NAN, f64::INFINITY] {
        let e = Fake(bad).save(&path).unwrap_err().to_string();
        assert!(e.contains("`weights[0]`") && e.contains("refusing"), "{e}");
        assert_eq!(std::fs::read_to_string(&path).unwrap(), "old");
    }
    Fake(2.5).save(&path).unwrap();
    assert_eq!(
        std::fs::read_to_string(&path).unwrap(),
        r#"{"weights":[2.5]}"#
    );
    let names: Vec<_> = std::fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert_eq!(names, vec![std::ffi::OsString::from("model.json")]);
    // A folder that does not exist: an error naming the path, nothing created.
    let missing = dir.path().join("no/such/dir/model.json");
    let e = Fake(1.0).save(&missing).unwrap_err().to_string();
    assert!(e.contains("no/such/dir"), "{e}");
}
