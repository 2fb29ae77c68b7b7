//! End-to-end tests of the `invdyn` binary: `invdyn dynamics` on temporary CSV files
//! against the independent PUMA 560 reference (`crates/dynamics/tests/data/puma560_reference.json`)
//! and against the library, the header and shape of every quantity, forward dynamics
//! inverting inverse dynamics, and clear failures (stderr `error: ...`, non-zero exit,
//! no panic) on bad input.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use invdyn::dynamics::{self as dy, Model, Workspace};
use nalgebra::DMatrix;

/// `(--quantity, --model)`: every quantity with the default model and with `--model
/// rigid` / `--model full`, and the deprecated spellings `tau-full` and `fd-full`.
const QUANTITIES: [(&str, Option<&str>); 14] = [
    ("tau", None),
    ("tau", Some("rigid")),
    ("tau", Some("full")),
    ("tau-full", None),
    ("gravity", None),
    ("gravity", Some("rigid")),
    ("mass", None),
    ("mass", Some("rigid")),
    ("fk", None),
    ("fk", Some("rigid")),
    ("fd", None),
    ("fd", Some("rigid")),
    ("fd", Some("full")),
    ("fd-full", None),
];

fn arm7_path() -> String {
    format!(
        "{}/crates/dynamics/models/arm7.urdf",
        env!("CARGO_MANIFEST_DIR")
    )
}

/// Runs the binary.
fn invdyn(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_invdyn"))
        .args(args)
        .output()
        .expect("the invdyn binary runs")
}

fn stdout(o: &Output) -> String {
    String::from_utf8(o.stdout.clone()).expect("utf-8 stdout")
}

fn stderr(o: &Output) -> String {
    String::from_utf8(o.stderr.clone()).expect("utf-8 stderr")
}

/// Asserts success and returns stdout.
fn ok(o: &Output) -> String {
    assert!(
        o.status.success(),
        "invdyn failed ({}): {}",
        o.status,
        stderr(o)
    );
    stdout(o)
}

/// Asserts a clean failure (exit status 1, one `error:` message, no output, no panic)
/// whose message contains every one of `needles`; returns the message.
fn fails_with(o: &Output, needles: &[&str]) -> String {
    let err = stderr(o);
    assert_eq!(o.status.code(), Some(1), "exit status; stderr: {err}");
    assert!(o.stdout.is_empty(), "no output on failure: {}", stdout(o));
    assert!(err.starts_with("error: "), "stderr: {err}");
    assert!(!err.contains("panicked"), "stderr: {err}");
    for n in needles {
        assert!(err.contains(n), "stderr lacks `{n}`: {err}");
    }
    err
}

/// `p1..pn` for each prefix.
fn names(prefixes: &[&str], n: usize) -> Vec<String> {
    prefixes
        .iter()
        .flat_map(|p| (1..=n).map(move |i| format!("{p}{i}")))
        .collect()
}

fn fmt_row(row: &[f64]) -> String {
    row.iter()
        .map(|v| format!("{v}"))
        .collect::<Vec<_>>()
        .join(",")
}

/// Writes a CSV file with `header` and `rows` into `dir`.
fn write_csv(dir: &Path, file: &str, header: &[String], rows: &[Vec<f64>]) -> PathBuf {
    let mut text = header.join(",");
    text.push('\n');
    for r in rows {
        text.push_str(&fmt_row(r));
        text.push('\n');
    }
    let path = dir.join(file);
    std::fs::write(&path, text).expect("write temp csv");
    path
}

/// Parses the CLI's output CSV.
fn parse_csv(text: &str) -> (Vec<String>, Vec<Vec<f64>>) {
    let mut lines = text.lines();
    let header = lines
        .next()
        .expect("a header line")
        .split(',')
        .map(str::to_string)
        .collect();
    let rows = lines
        .map(|l| {
            l.split(',')
                .map(|v| v.parse::<f64>().unwrap_or_else(|_| panic!("number: {v}")))
                .collect()
        })
        .collect();
    (header, rows)
}

/// The first `count` rows of the array of arrays `key` in a JSON text (a tiny reader for
/// the reference file's compact `"key":[[a,b,...],[...],...]`; serde_json is not a
/// dependency of the umbrella crate).
fn json_rows(text: &str, key: &str, count: usize) -> Vec<Vec<f64>> {
    // The data arrays are the only values of this key that open with `[[` (`meta`
    // describes some keys with strings).
    let pattern = format!("\"{key}\":[[");
    let start = text.find(&pattern).unwrap_or_else(|| panic!("key {key}"));
    let mut s = &text[start + pattern.len() - 1..];
    let mut rows = Vec::new();
    while rows.len() < count {
        let open = s.find('[').expect("row [");
        let close = s.find(']').expect("row ]");
        let row = s[open + 1..close]
            .split(',')
            .map(|v| v.trim().parse::<f64>().expect("number"))
            .collect();
        rows.push(row);
        s = &s[close + 1..];
    }
    rows
}

fn reference_text() -> String {
    let path = format!(
        "{}/crates/dynamics/tests/data/puma560_reference.json",
        env!("CARGO_MANIFEST_DIR")
    );
    std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{path}: {e}"))
}

fn assert_close(what: &str, got: &[f64], want: &[f64], abs: f64, rel: f64) {
    assert_eq!(got.len(), want.len(), "{what}: length");
    for (i, (g, w)) in got.iter().zip(want).enumerate() {
        assert!(
            (g - w).abs() <= abs + rel * w.abs(),
            "{what}[{i}]: got {g}, want {w}"
        );
    }
}

/// Deterministic pseudo-random states within +-`scale` (a small LCG; no rand needed).
fn states(n: usize, rows: usize, seed: u64, scale: [f64; 3]) -> Vec<Vec<f64>> {
    let mut x = seed;
    let mut next = || {
        x = x
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((x >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
    };
    (0..rows)
        .map(|_| (0..3 * n).map(|k| scale[k / n] * next()).collect())
        .collect()
}

/// The library's answer for one quantity on one row (`q, qd, third`), row-major, for the
/// full model or (`rigid`) the rigid body.
fn library(model: &Model, quantity: &str, rigid: bool, row: &[f64]) -> Vec<f64> {
    let n = model.dof();
    let mut ws = Workspace::new(model);
    let (q, qd, x) = (&row[..n], &row[n..2 * n], &row[2 * n..3 * n]);
    let mut out = vec![0.0; n];
    match (quantity, rigid) {
        ("tau", true) => dy::rne(model, &mut ws, q, qd, x, &mut out).unwrap(),
        ("tau" | "tau-full", false) => {
            dy::inverse_dynamics(model, &mut ws, q, qd, x, &mut out).unwrap()
        }
        ("gravity", _) => dy::gravity_torque(model, &mut ws, q, &mut out).unwrap(),
        ("fd", true) => dy::forward_dynamics(model, &mut ws, q, qd, x, &mut out).unwrap(),
        ("fd" | "fd-full", false) => {
            dy::forward_dynamics_full(model, &mut ws, q, qd, x, &mut out).unwrap()
        }
        ("mass", _) => {
            let mut m = DMatrix::zeros(n, n);
            if rigid {
                dy::mass_matrix(model, &mut ws, q, &mut m).unwrap();
            } else {
                dy::mass_matrix_full(model, &mut ws, q, &mut m).unwrap();
            }
            // DMatrix is column-major; the CLI writes row-major.
            return m.transpose().as_slice().to_vec();
        }
        ("fk", _) => {
            let (r, p) = dy::kinematics::forward_kinematics_matrix(model, &mut ws, q).unwrap();
            let mut v = p.as_slice().to_vec();
            v.extend(r.transpose().as_slice());
            return v;
        }
        (other, _) => panic!("unknown quantity {other}"),
    }
    out
}

fn input_header(quantity: &str, n: usize) -> Vec<String> {
    let third = if quantity.starts_with("fd") {
        "tau"
    } else {
        "qdd"
    };
    names(&["q", "qd", third], n)
}

fn output_header(quantity: &str, n: usize) -> Vec<String> {
    match quantity {
        "tau" | "tau-full" => names(&["tau"], n),
        "gravity" => names(&["g"], n),
        "fd" | "fd-full" => names(&["qdd"], n),
        "mass" => (1..=n)
            .flat_map(|i| (1..=n).map(move |j| format!("m{i}{j}")))
            .collect(),
        "fk" => "x,y,z,r11,r12,r13,r21,r22,r23,r31,r32,r33"
            .split(',')
            .map(str::to_string)
            .collect(),
        other => panic!("unknown quantity {other}"),
    }
}

#[test]
fn tau_matches_the_independent_reference() {
    let text = reference_text();
    let k = 8;
    let (q, qd, qdd) = (
        json_rows(&text, "q", k),
        json_rows(&text, "qd", k),
        json_rows(&text, "qdd", k),
    );
    let g_ref = json_rows(&text, "g", k);
    let rows: Vec<Vec<f64>> = (0..k)
        .map(|i| [q[i].clone(), qd[i].clone(), qdd[i].clone()].concat())
        .collect();
    let dir = tempfile::tempdir().unwrap();
    let input = write_csv(
        dir.path(),
        "states.csv",
        &names(&["q", "qd", "qdd"], 6),
        &rows,
    );
    let input = input.to_str().unwrap();

    // The default is the full model (RTB's rne); --model rigid the rigid body.
    for (extra, field) in [
        (&[][..], "tau_full"),
        (&["--model", "full"][..], "tau_full"),
        (&["--model", "rigid"][..], "tau_rigid"),
    ] {
        let tau_ref = json_rows(&text, field, k);
        let mut args = vec![
            "dynamics",
            "--robot",
            "puma560",
            "--input",
            input,
            "--quantity",
            "tau",
        ];
        args.extend(extra);
        let (header, tau) = parse_csv(&ok(&invdyn(&args)));
        assert_eq!(header, names(&["tau"], 6));
        assert_eq!(tau.len(), k);
        for i in 0..k {
            // Wrist torques are tiny: absolute plus relative tolerance.
            assert_close(
                &format!("{field} row {i}"),
                &tau[i],
                &tau_ref[i],
                1e-9,
                1e-9,
            );
        }
    }
    let (_, g) = parse_csv(&ok(&invdyn(&[
        "dynamics",
        "--robot",
        "puma560",
        "--input",
        input,
        "--quantity",
        "gravity",
    ])));
    for i in 0..k {
        assert_close(&format!("g row {i}"), &g[i], &g_ref[i], 1e-9, 1e-9);
    }
}

/// Every quantity, on the PUMA 560 and on the 7-DOF URDF arm: the header, the shape, and
/// values equal (bit for bit: the output round-trips) to calling the library directly.
#[test]
fn every_quantity_has_its_header_shape_and_the_library_values() {
    let dir = tempfile::tempdir().unwrap();
    let arm7 = arm7_path();
    let cases: [(&str, Option<&str>, Model); 2] = [
        ("puma560", None, Model::load("puma560").unwrap()),
        (
            arm7.as_str(),
            Some("tool0"),
            dy::urdf::from_urdf_file(Path::new(&arm7), Some("tool0")).unwrap(),
        ),
    ];
    for (robot, tip, model) in &cases {
        let n = model.dof();
        let rows = states(n, 5, 7, [2.0, 1.5, 4.0]);
        for (quantity, choice) in QUANTITIES {
            let file = format!("{}_{quantity}.csv", model.name());
            let input = write_csv(dir.path(), &file, &input_header(quantity, n), &rows);
            let mut args = vec!["dynamics", "--robot", robot];
            if let Some(t) = tip {
                args.extend(["--tip", t]);
            }
            args.extend(["--input", input.to_str().unwrap(), "--quantity", quantity]);
            if let Some(c) = choice {
                args.extend(["--model", c]);
            }
            let o = invdyn(&args);
            let (header, out) = parse_csv(&ok(&o));
            let deprecated = quantity.ends_with("-full");
            assert_eq!(
                stderr(&o).contains("deprecated"),
                deprecated,
                "{quantity}: {}",
                stderr(&o)
            );
            let rigid = choice == Some("rigid");
            let what = format!("{} {quantity} {choice:?}", model.name());
            assert_eq!(header, output_header(quantity, n), "{what}");
            assert_eq!(out.len(), rows.len(), "{what}: rows");
            for (r, (got, row)) in out.iter().zip(&rows).enumerate() {
                let want = library(model, quantity, rigid, row);
                assert_eq!(got.len(), header.len(), "{what} row {r}: width");
                for (g, w) in got.iter().zip(&want) {
                    assert_eq!(
                        g.to_bits(),
                        w.to_bits(),
                        "{what} row {r}: {got:?} vs {want:?}"
                    );
                }
            }
        }
    }
}

/// `fd` inverts `tau` with the same `--model` (and `fd-full` inverts `tau-full`), through
/// CSV files; the full and the rigid model differ.
#[test]
fn forward_dynamics_inverts_inverse_dynamics() {
    let dir = tempfile::tempdir().unwrap();
    let mut taus = Vec::new();
    for (inverse, forward, extra) in [
        ("tau", "fd", &[][..]),
        ("tau", "fd", &["--model", "rigid"][..]),
        ("tau-full", "fd-full", &[][..]),
    ] {
        let n = 6;
        let rows = states(n, 6, 42, [2.5, 2.0, 5.0]);
        let input = write_csv(dir.path(), "in.csv", &names(&["q", "qd", "qdd"], n), &rows);
        let mut args = vec![
            "dynamics",
            "--robot",
            "puma560",
            "--input",
            input.to_str().unwrap(),
            "--quantity",
            inverse,
        ];
        args.extend(extra);
        let (_, tau) = parse_csv(&ok(&invdyn(&args)));
        taus.push(tau.clone());
        let fd_rows: Vec<Vec<f64>> = rows
            .iter()
            .zip(&tau)
            .map(|(r, t)| [&r[..2 * n], &t[..]].concat())
            .collect();
        let fd_input = write_csv(
            dir.path(),
            "fd.csv",
            &names(&["q", "qd", "tau"], n),
            &fd_rows,
        );
        let out_path = dir.path().join("qdd.csv");
        let mut args = vec![
            "dynamics",
            "--robot",
            "puma560",
            "--input",
            fd_input.to_str().unwrap(),
            "--quantity",
            forward,
            "--output",
            out_path.to_str().unwrap(),
        ];
        args.extend(extra);
        let o = invdyn(&args);
        assert!(ok(&o).is_empty(), "--output leaves stdout empty");
        let (header, qdd) = parse_csv(&std::fs::read_to_string(&out_path).unwrap());
        assert_eq!(header, names(&["qdd"], n));
        for (r, (got, row)) in qdd.iter().zip(&rows).enumerate() {
            assert_close(
                &format!("{forward} {extra:?} row {r}"),
                got,
                &row[2 * n..],
                1e-9,
                1e-9,
            );
        }
    }
    // The deprecated tau-full is the default tau; the rigid torques differ from both.
    assert_eq!(taus[0], taus[2]);
    let gap = taus[0]
        .iter()
        .flatten()
        .zip(taus[1].iter().flatten())
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max);
    assert!(gap > 0.1, "full and rigid tau differ by only {gap}");
}

#[test]
fn gravity_mass_and_fk_need_only_q() {
    let dir = tempfile::tempdir().unwrap();
    let rows = states(6, 3, 3, [2.0, 1.0, 1.0]);
    let q_only: Vec<Vec<f64>> = rows.iter().map(|r| r[..6].to_vec()).collect();
    let short = write_csv(dir.path(), "q.csv", &names(&["q"], 6), &q_only);
    let full = write_csv(
        dir.path(),
        "full.csv",
        &names(&["q", "qd", "qdd"], 6),
        &rows,
    );
    for quantity in ["gravity", "mass", "fk"] {
        let run = |p: &Path| {
            ok(&invdyn(&[
                "dynamics",
                "--robot",
                "puma560",
                "--input",
                p.to_str().unwrap(),
                "--quantity",
                quantity,
            ]))
        };
        assert_eq!(run(&short), run(&full), "{quantity}: qd, qdd are ignored");
    }
    // ... but tau needs them, and says which one is missing.
    let o = invdyn(&[
        "dynamics",
        "--robot",
        "puma560",
        "--input",
        short.to_str().unwrap(),
        "--quantity",
        "tau",
    ]);
    fails_with(
        &o,
        &[
            "bad header",
            "missing columns `qd1`",
            "q1..q6,qd1..qd6,qdd1..qdd6",
        ],
    );
}

#[test]
fn stdin_input_and_default_urdf_tip() {
    use std::io::Write;
    use std::process::Stdio;
    let arm7 = arm7_path();
    let input = "q1,q2,q3,q4,q5,q6,q7\n0,0,0,0,0,0,0\n";
    let fk_z = |tip: Option<&str>| {
        let mut args = vec!["dynamics", "--robot", arm7.as_str()];
        if let Some(t) = tip {
            args.extend(["--tip", t]);
        }
        args.extend(["--input", "-", "--quantity", "fk"]);
        let mut child = Command::new(env!("CARGO_BIN_EXE_invdyn"))
            .args(&args)
            .stdin(Stdio::piped())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        child
            .stdin
            .take()
            .unwrap()
            .write_all(input.as_bytes())
            .unwrap();
        let (_, rows) = parse_csv(&ok(&child.wait_with_output().unwrap()));
        rows[0][2]
    };
    // Standing straight up: the flange (tool0) is 45 mm beyond link7's frame, the default tip.
    let (at_tool0, at_link7) = (fk_z(Some("tool0")), fk_z(None));
    assert!((at_tool0 - 1.286).abs() < 1e-12, "{at_tool0}");
    assert!((at_tool0 - at_link7 - 0.045).abs() < 1e-12, "{at_link7}");
}

#[test]
fn version_names_the_release_and_the_commit_of_a_checkout() {
    let out = ok(&invdyn(&["--version"]));
    let want = format!("invdyn {}", env!("CARGO_PKG_VERSION"));
    assert!(out.starts_with(&want), "{out}");
    // Built inside a git checkout (as these tests are), the line names HEAD's commit.
    let head = std::process::Command::new("git")
        .args(["rev-parse", "HEAD"])
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .ok()
        .filter(|o| o.status.success())
        .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_string());
    if let Some(commit) = head.filter(|_| std::env::var("INVDYN_GIT_COMMIT").is_err()) {
        assert_eq!(out.trim(), format!("{want} (git {commit})"));
    }
}

#[test]
fn robots_lists_the_shipped_robots_with_their_dof() {
    let out = ok(&invdyn(&["robots"]));
    let lines: Vec<Vec<&str>> = out
        .lines()
        .map(|l| l.split_whitespace().collect())
        .collect();
    assert_eq!(lines[0], ["name", "dof", "source"]);
    let urdfs = dy::robot_file::SHIPPED_URDF.iter().map(|(n, _)| *n);
    let names: Vec<&str> = dy::robot_file::shipped_names()
        .into_iter()
        .chain(urdfs)
        .collect();
    assert_eq!(lines.len(), 1 + names.len(), "{out}");
    for name in &names {
        // every listed name loads, with the dof shown
        let dof = Model::load(name).unwrap().dof().to_string();
        assert!(
            lines.iter().any(|l| l[..2] == [*name, dof.as_str()]),
            "{name} {dof} missing from:\n{out}"
        );
    }
    assert!(names.contains(&"puma560.urdf"));
    // the columns are aligned: dof and source start at the same place on every line
    let at = |l: &str, w: &str| l.find(w).unwrap();
    let first = out.lines().next().unwrap();
    for l in out.lines().skip(1) {
        let dof_end = at(first, "dof") + 3;
        assert!(
            l[..dof_end].ends_with(|c: char| c.is_ascii_digit()),
            "{out}"
        );
        let source = &l[at(first, "source")..];
        assert!(
            source.starts_with("robot file") || source.starts_with("URDF"),
            "{out}"
        );
    }
}

#[test]
fn list_aligns_the_descriptions_after_the_longest_name() {
    let out = ok(&invdyn(&["list"]));
    let names = invdyn::experiments::EXPERIMENTS;
    let sweeps = invdyn::experiments::sweep::SWEEPS;
    let width = names
        .iter()
        .map(|e| e.name.len())
        .chain(sweeps.iter().map(|s| s.name.len()))
        .max()
        .unwrap();
    assert!(
        width > 10,
        "no name longer than the old 10 columns: the test cannot fail"
    );
    let lines: Vec<&str> = out.lines().collect();
    assert_eq!(lines.len(), names.len() + sweeps.len() + 2, "{out}");
    assert_eq!(lines[0], "experiments (invdyn run NAME):");
    assert_eq!(lines[names.len() + 1], "sweeps (invdyn sweep NAME):");
    let entries = names
        .iter()
        .map(|e| (e.name, e.description))
        .chain(sweeps.iter().map(|s| (s.name, s.description)));
    let listed = lines[1..=names.len()]
        .iter()
        .chain(&lines[names.len() + 2..]);
    for (line, (name, description)) in listed.zip(entries) {
        assert_eq!(*line, format!("  {name:<width$}  {description}"));
        assert_eq!(&line[width + 2..width + 4], "  ", "{line}");
        assert_ne!(&line[width + 4..width + 5], " ", "{line}");
    }
}

#[test]
fn run_help_names_the_output_files() {
    let out = ok(&invdyn(&["run", "--help"]));
    let at = out.find("--out").expect("--out in `invdyn run --help`");
    let text = &out[at..];
    for file in ["summary.json", "table.md", "run.mcap"] {
        assert!(
            text.contains(file),
            "`invdyn run --help` does not name {file}:\n{out}"
        );
    }
}

#[test]
fn bad_input_fails_with_a_clear_message() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let good_rows = states(6, 3, 1, [1.0, 1.0, 1.0]);
    let header = names(&["q", "qd", "qdd"], 6);
    let good = write_csv(d, "good.csv", &header, &good_rows);
    let run = |robot: &str, input: &Path, quantity: &str, extra: &[&str]| {
        let mut args = vec![
            "dynamics",
            "--robot",
            robot,
            "--input",
            input.to_str().unwrap(),
            "--quantity",
            quantity,
        ];
        args.extend(extra);
        invdyn(&args)
    };
    let text = |name: &str, body: &str| {
        let p = d.join(name);
        std::fs::write(&p, body).unwrap();
        p
    };
    let good_text = std::fs::read_to_string(&good).unwrap();

    // A misspelled column: its position, what it should be, the expected header.
    let p = text("typo.csv", &good_text.replacen("qd3", "qdd3", 1));
    fails_with(
        &run("puma560", &p, "tau", &[]),
        &["typo.csv", "column 9 is `qdd3`, expected `qd3`", "6 DOF"],
    );
    // The header of a 6-DOF robot given to a 7-DOF one.
    fails_with(
        &run(&arm7_path(), &good, "tau", &["--tip", "tool0"]),
        &["column 7 is `qd1`, expected `q7`", "arm7 (7 DOF)"],
    );
    // An extra column.
    let p = text("extra.csv", &good_text.replacen("qdd6", "qdd6,foo", 1));
    fails_with(
        &run("puma560", &p, "tau", &[]),
        &["unexpected column 19 (`foo`)"],
    );
    // A row with a missing field.
    let mut lines: Vec<String> = good_text.lines().map(str::to_string).collect();
    lines[2] = lines[2].rsplit_once(',').unwrap().0.to_string();
    let p = text("short.csv", &(lines.join("\n") + "\n"));
    fails_with(
        &run("puma560", &p, "tau", &[]),
        &["row 2 (line 3) has 17 fields, the header has 18"],
    );
    // NaN, infinity, garbage and nothing: row, line, column number and name.
    for (bad, reason) in [
        ("", "the value is empty"),
        ("NaN", "is not finite"),
        ("inf", "is not finite"),
        ("1.2.3", "`1.2.3` is not a number"),
    ] {
        let mut rows: Vec<String> = good_text.lines().map(str::to_string).collect();
        let mut fields: Vec<&str> = rows[3].split(',').collect();
        fields[7] = bad;
        rows[3] = fields.join(",");
        let p = text("bad_value.csv", &(rows.join("\n") + "\n"));
        fails_with(
            &run("puma560", &p, "tau", &[]),
            &["row 3 (line 4), column 8 `qd2`", reason],
        );
    }
    // An empty file.
    let p = text("empty.csv", "");
    fails_with(&run("puma560", &p, "tau", &[]), &["the input is empty"]);
    // A missing file.
    fails_with(
        &run("puma560", &d.join("nope.csv"), "tau", &[]),
        &["cannot read", "nope.csv"],
    );
    // An unknown robot: the shipped names are listed.
    fails_with(
        &run("no_such_robot", &good, "tau", &[]),
        &["unknown robot `no_such_robot`", "puma560", "crs_a460"],
    );
    // A deprecated full-model quantity with --model rigid.
    fails_with(
        &run("puma560", &good, "tau-full", &["--model", "rigid"]),
        &["tau-full", "--model rigid"],
    );
    // A robot path that names no file: not an unknown robot.
    for (robot, extra) in [
        ("no_such_arm.urdf", &[][..]),
        ("no_such_arm.urdf", &["--tip", "tool0"][..]),
        ("robots/none.toml", &[][..]),
    ] {
        let e = fails_with(&run(robot, &good, "tau", extra), &["no such file", robot]);
        assert!(!e.contains("unknown robot"), "{e}");
    }
    // --tip on a robot that is not a URDF.
    fails_with(
        &run("puma560", &good, "tau", &["--tip", "tool0"]),
        &["--tip applies only to URDF robots", "`puma560`"],
    );
    // A tip link that the URDF does not have.
    fails_with(
        &run(&arm7_path(), &good, "tau", &["--tip", "nolink"]),
        &["cannot load robot", "nolink"],
    );
    // An unwritable output.
    fails_with(
        &run(
            "puma560",
            &good,
            "tau",
            &["--output", "/nonexistent-dir/x.csv"],
        ),
        &["cannot write /nonexistent-dir/x.csv"],
    );
    // An unknown quantity is a usage error (clap, exit status 2).
    let o = run("puma560", &good, "jerk", &[]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o).contains("invalid value 'jerk'"),
        "{}",
        stderr(&o)
    );
}
