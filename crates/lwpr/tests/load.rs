//! Loads are checked (issue 14): a saved model whose arrays were truncated, resized or
//! given NaN / 1e309 / negative / null values, whose sizes exceed the limits, or whose
//! invariants are broken is refused with an error naming the field; no corruption
//! panics, at load or at the first update or prediction after a load that succeeded.

mod common;

use common::{Rng, cross};
use invdyn_lwpr::{Lwpr, LwprConfig, LwprError, MatrixSpec};
use serde_json::{Value, json};

/// A small model trained on 400 samples, two inputs, two outputs.
fn model(config: LwprConfig) -> Lwpr {
    let mut m = Lwpr::new(config, 2, 2).unwrap();
    let mut rng = Rng::new(11);
    for _ in 0..400 {
        let x = [rng.range(-1.0, 1.0), rng.range(-1.0, 1.0)];
        m.update(&x, &[cross(x[0], x[1]), x[0] * x[1]]).unwrap();
    }
    m
}

fn tuned() -> LwprConfig {
    LwprConfig {
        init_d: MatrixSpec::Scalar(50.0),
        init_alpha: MatrixSpec::Scalar(250.0),
        w_gen: 0.2,
        ..LwprConfig::default()
    }
}

fn load_error(text: &str) -> String {
    match Lwpr::from_json(text) {
        Err(e) => e.to_string(),
        Ok(_) => panic!("accepted: {}", &text[..text.len().min(300)]),
    }
}

/// Applies `edit` to the parsed file and returns the load error.
fn edited(good: &Value, edit: impl FnOnce(&mut Value)) -> String {
    let mut v = good.clone();
    edit(&mut v);
    load_error(&v.to_string())
}

#[test]
fn corrupted_arrays_and_values_are_refused_naming_the_field() {
    let m = model(tuned());
    let text = m.to_json().unwrap();
    let good: Value = serde_json::from_str(&text).unwrap();
    assert!(Lwpr::from_json(&text).is_ok());

    // every stored field, one value short or one too many
    let names: Vec<String> = good["outputs"][1]["fields"]
        .as_object()
        .unwrap()
        .keys()
        .cloned()
        .collect();
    assert_eq!(names.len(), 24);
    for name in &names {
        let e = edited(&good, |v| {
            v["outputs"][1]["fields"][name.as_str()]
                .as_array_mut()
                .unwrap()
                .pop();
        });
        assert!(
            e.contains(&format!("`outputs[1].fields.{name}` has")),
            "{name}: {e}"
        );
        let e = edited(&good, |v| {
            v["outputs"][1]["fields"][name.as_str()]
                .as_array_mut()
                .unwrap()
                .push(json!(0.5));
        });
        assert!(
            e.contains(&format!("`outputs[1].fields.{name}`")),
            "{name}: {e}"
        );
        // null (what NaN used to be saved as) and a string
        for bad in [json!(null), json!("x")] {
            let e = edited(&good, |v| {
                v["outputs"][1]["fields"][name.as_str()][2] = bad.clone();
            });
            assert!(
                e.contains(&format!("`outputs[1].fields.{name}[2]`")),
                "{name}: {e}"
            );
        }
        // missing
        let e = edited(&good, |v| {
            v["outputs"][1]["fields"]
                .as_object_mut()
                .unwrap()
                .remove(name.as_str());
        });
        assert!(
            e.contains(&format!("`outputs[1].fields.{name}` is missing")),
            "{name}: {e}"
        );
    }

    // (edit, text the error must contain)
    type Edit = Box<dyn Fn(&mut Value)>;
    let cases: Vec<(Edit, &str)> = vec![
        (
            Box::new(|v| v["format"] = json!("invdyn-lwpr/9")),
            "`format`",
        ),
        (
            Box::new(|v| v["n_in"] = json!(3)),
            "`mean_x` has 2 entries, expected 3",
        ),
        (
            Box::new(|v| v["n_in"] = json!(1_000_000)),
            "`n_in` = 1000000",
        ),
        (Box::new(|v| v["n_in"] = json!(-1)), "`n_in`"),
        (
            Box::new(|v| v["n_out"] = json!(3)),
            "`outputs` has 2 entries, expected 3",
        ),
        (
            Box::new(|v| v["config"]["max_rfs"] = json!(u64::MAX)),
            "`max_rfs` = 18446744073709551615",
        ),
        (
            Box::new(|v| v["config"]["max_rfs"] = json!(3)),
            "`outputs[0].n_rfs`",
        ),
        (
            Box::new(|v| v["config"]["norm_out"] = json!(1e-320)),
            "`norm_out` = 1e-320",
        ),
        (
            Box::new(|v| v["config"]["w_gne"] = json!(0.1)),
            "`config.w_gne`",
        ),
        (
            Box::new(|v| v["config"]["w_gen"] = json!("high")),
            "`config.w_gen`",
        ),
        (
            Box::new(|v| v["mean_x"].as_array_mut().unwrap().truncate(1)),
            "`mean_x` has 1 entries",
        ),
        (Box::new(|v| v["var_x"][0] = json!(-1.0)), "`var_x[0]` = -1"),
        (Box::new(|v| v["n_data"] = json!(-5)), "`n_data`"),
        (Box::new(|v| v["outliers"] = json!(-1)), "`outliers`"),
        (
            Box::new(|v| v["extra"] = json!(1)),
            "`extra`: unknown field",
        ),
        (
            Box::new(|v| {
                v.as_object_mut().unwrap().remove("outputs");
            }),
            "`outputs`: missing field",
        ),
        (
            Box::new(|v| v["outputs"][0]["n_rfs"] = json!(-1)),
            "`outputs[0].n_rfs`",
        ),
        (
            Box::new(|v| v["outputs"][0]["n_rfs"] = json!(10_000)),
            "`outputs[0].n_rfs` = 10000 exceeds max_rfs = 2000",
        ),
        (
            Box::new(|v| v["outputs"][0]["n_projections"][0] = json!(-2)),
            "`outputs[0].n_projections[0]`",
        ),
        (
            Box::new(|v| v["outputs"][0]["n_projections"][0] = json!(3)),
            "`outputs[0].n_projections[0]` = 3 must lie in 1..=2",
        ),
        (
            Box::new(|v| v["outputs"][0]["n_projections"][0] = json!(0)),
            "`outputs[0].n_projections[0]` = 0",
        ),
        (
            Box::new(|v| {
                v["outputs"][0]["n_projections"]
                    .as_array_mut()
                    .unwrap()
                    .pop();
            }),
            "`outputs[0].n_projections` has",
        ),
        (
            Box::new(|v| {
                v["outputs"][0]["trustworthy"].as_array_mut().unwrap().pop();
            }),
            "`outputs[0].trustworthy` has",
        ),
        (
            Box::new(|v| v["outputs"][0]["trustworthy"][0] = json!(2)),
            "`outputs[0].trustworthy[0]`",
        ),
        (
            Box::new(|v| v["outputs"][0]["stats"]["created"] = json!(-1)),
            "`outputs[0].stats.created`",
        ),
        (
            Box::new(|v| v["outputs"][0]["stats"]["created"] = json!(1)),
            "`outputs[0].stats.created` = 1",
        ),
        (
            Box::new(|v| v["outputs"][0]["stats"]["created_from_prior"] = json!(1_000_000)),
            "`outputs[0].stats.created_from_prior`",
        ),
        (
            Box::new(|v| v["outputs"][0]["fields"]["bogus"] = json!([])),
            "`outputs[0].fields.bogus`: unknown field",
        ),
        (
            Box::new(|v| v["outputs"][1]["fields"]["SSs2"][0] = json!(-1.0)),
            "`outputs[1].fields.SSs2[0]` = -1 must be positive",
        ),
        (
            Box::new(|v| v["outputs"][1]["fields"]["SSs2"][0] = json!(0.0)),
            "`outputs[1].fields.SSs2[0]` = 0",
        ),
        (
            Box::new(|v| v["outputs"][1]["fields"]["sum_w"][1] = json!(0.0)),
            "`outputs[1].fields.sum_w[1]`",
        ),
        (
            Box::new(|v| v["outputs"][1]["fields"]["lambda"][1] = json!(1.5)),
            "`outputs[1].fields.lambda[1]` = 1.5",
        ),
        (
            Box::new(|v| v["outputs"][1]["fields"]["n_data"][0] = json!(-3.0)),
            "`outputs[1].fields.n_data[0]`",
        ),
        (
            Box::new(|v| v["outputs"][1]["fields"]["sum_e_cv2"][0] = json!(-3.0)),
            "`outputs[1].fields.sum_e_cv2[0]`",
        ),
        (
            Box::new(|v| v["outputs"][1]["fields"]["SSp"][0] = json!(-3.0)),
            "`outputs[1].fields.SSp[0]`",
        ),
        (
            Box::new(|v| v["outputs"][1]["fields"]["sum_e2"][0] = json!(-3.0)),
            "`outputs[1].fields.sum_e2[0]`",
        ),
        (
            Box::new(|v| v["outputs"][1]["fields"]["var_x"][0] = json!(-3.0)),
            "`outputs[1].fields.var_x",
        ),
        (
            Box::new(|v| v["outputs"][1]["fields"]["alpha"][0] = json!(-3.0)),
            "`outputs[1].fields.alpha",
        ),
        (
            Box::new(|v| v["outputs"][1]["fields"]["U"][0] = json!(7.0)),
            "`outputs[1].fields.U`: projection 0",
        ),
        (
            Box::new(|v| v["outputs"][1]["fields"]["D"][0] = json!(1234.5)),
            "`outputs[1].fields.D`: entry 0",
        ),
        (
            Box::new(|v| v["outputs"][1]["fields"]["M"][0] = json!(-1e200)),
            "`outputs[1].fields.D`",
        ),
    ];
    for (i, (edit, expected)) in cases.iter().enumerate() {
        let e = edited(&good, |v| edit(v));
        assert!(
            e.contains(expected),
            "case {i}: expected `{expected}` in: {e}"
        );
    }
    // the gradient trace `r` may be negative (the reference's 1 / (1 - h) for h > 1)
    let mut v = good.clone();
    v["outputs"][1]["fields"]["r"][0] = json!(-3.0);
    assert!(Lwpr::from_json(&v.to_string()).is_ok());

    // syntax errors name the field they occur in: NaN, 1e309 and a truncated array
    let ss2 = "\"SSs2\":[";
    let at = text.rfind(ss2).unwrap() + ss2.len();
    for (bad, what) in [
        ("NaN,", "expected value"),
        ("1e309,", "number out of range"),
    ] {
        let t = format!("{}{bad}{}", &text[..at], &text[at..]);
        let e = load_error(&t);
        assert!(e.contains(what) && e.contains("`SSs2[0]`"), "{bad}: {e}");
    }
    let t = format!("{}1.0,2.0,1e999", &text[..at]);
    let e = load_error(&t);
    assert!(e.contains("`SSs2[2]`"), "{e}");
    assert!(matches!(
        Lwpr::from_json(&text[..at + 3]),
        Err(LwprError::Json(_) | LwprError::InvalidModel(_))
    ));
    // multi-byte characters before an error do not disturb the diagnosis
    let t = format!("{}\u{e9}\u{e9}{}", &text[..at], &text[at..]);
    let e = load_error(&t);
    assert!(e.contains("SSs2"), "{e}");
}

#[test]
fn the_full_metric_is_checked() {
    let m = model(LwprConfig {
        diag_only: false,
        ..tuned()
    });
    let good: Value = serde_json::from_str(&m.to_json().unwrap()).unwrap();
    // M must stay upper triangular; D must be M^T M and symmetric
    let e = edited(&good, |v| v["outputs"][0]["fields"]["M"][2] = json!(0.5));
    assert!(
        e.contains("`outputs[0].fields.M`: receptive field 0 is not upper triangular at (1, 0)"),
        "{e}"
    );
    let e = edited(&good, |v| v["outputs"][0]["fields"]["D"][1] = json!(0.5));
    assert!(e.contains("`outputs[0].fields.D`: entry (0, 1)"), "{e}");
    let e = edited(&good, |v| {
        v["outputs"][0]["fields"]["D"][1] = json!(0.5);
        v["outputs"][0]["fields"]["D"][2] = json!(0.5);
    });
    assert!(e.contains("`outputs[0].fields.D`: entry (0, 1)"), "{e}");
}

/// Deterministic corruptions of a saved model: byte changes, digit changes, deletions,
/// insertions and truncations. None may panic, at load or afterwards.
#[test]
fn a_thousand_corrupted_models_never_panic() {
    let mut configs = vec![
        tuned(),
        LwprConfig {
            diag_only: false,
            meta: true,
            ..tuned()
        },
    ];
    configs.push(LwprConfig::default());
    let texts: Vec<String> = configs
        .into_iter()
        .map(|c| model(c).to_json().unwrap())
        .collect();
    let mut rng = Rng::new(2024);
    let (mut loaded, mut refused) = (0, 0);
    let tokens = [
        "NaN", "1e309", "-1", "null", "[]", "{}", "0", "1e308", "\"", ",", "]", "-0", "5e-324",
    ];
    for i in 0..1200 {
        let text = &texts[i % texts.len()];
        let b = text.as_bytes();
        let mut t: Vec<u8> = b.to_vec();
        let edits = 1 + (rng.next_u64() % 3) as usize;
        for _ in 0..edits {
            let at = (rng.next_u64() as usize) % t.len();
            match rng.next_u64() % 5 {
                0 => t[at] = b"0123456789-.,e[]{}\":"[(rng.next_u64() % 20) as usize],
                1 => {
                    if t[at].is_ascii_digit() {
                        t[at] = b'0' + (rng.next_u64() % 10) as u8;
                    }
                }
                2 => {
                    let end = (at + 1 + (rng.next_u64() % 20) as usize).min(t.len());
                    t.drain(at..end);
                }
                3 => {
                    let tok = tokens[(rng.next_u64() as usize) % tokens.len()];
                    t.splice(at..at, tok.bytes());
                }
                _ => t.truncate(at.max(1)),
            }
            if t.is_empty() {
                t.push(b'{');
            }
        }
        let s = String::from_utf8_lossy(&t).into_owned();
        match Lwpr::from_json(&s) {
            Err(e) => {
                refused += 1;
                assert!(!e.to_string().is_empty());
            }
            Ok(mut m) => {
                loaded += 1;
                // whatever loaded is usable: predictions are finite or errors, updates
                // succeed or are refused, and the result saves and loads again
                let n = m.n_in();
                let x: Vec<f64> = (0..n).map(|k| 0.1 * k as f64 - 0.3).collect();
                let mut y = vec![0.0; m.n_out()];
                if m.predict(&x, &mut y).is_ok() {
                    assert!(y.iter().all(|v| v.is_finite()));
                }
                let before = m.to_json().unwrap();
                let t = vec![0.5; m.n_out()];
                if m.update(&x, &t).is_err() {
                    assert_eq!(m.to_json().unwrap(), before);
                }
                let again = Lwpr::from_json(&m.to_json().unwrap()).unwrap();
                assert_eq!(again.to_json().unwrap(), m.to_json().unwrap());
            }
        }
    }
    eprintln!("{loaded} corrupted models loaded, {refused} refused");
    assert!(
        refused > 100 && loaded > 100,
        "{loaded} loaded, {refused} refused"
    );
}

#[test]
fn save_is_atomic_and_files_round_trip() {
    let m = model(tuned());
    let dir = std::env::temp_dir().join(format!("invdyn-lwpr-load-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("model.json");
    m.save(&path).unwrap();
    m.save(&path).unwrap(); // overwrite in place
    let names: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert_eq!(names, vec![std::ffi::OsString::from("model.json")]);
    assert_eq!(
        Lwpr::load(&path).unwrap().to_json().unwrap(),
        m.to_json().unwrap()
    );
    // a save into a missing directory fails and leaves nothing behind
    assert!(m.save(dir.join("no/such/dir/model.json")).is_err());
    std::fs::remove_dir_all(&dir).unwrap();
}
