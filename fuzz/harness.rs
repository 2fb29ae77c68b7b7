//! The fuzz harnesses of invdyn: one function per target, shared by the cargo-fuzz
//! targets in `fuzz_targets/` (nightly, libFuzzer) and by `tests/fuzz_corpus.rs`, which
//! replays every file of `fuzz/corpus/<target>/` on stable as an ordinary test.
//!
//! Each harness feeds its bytes to a parser of user input and, when the input is
//! accepted, exercises what was built. A harness never panics on any input; it panics
//! only to report a bug: a panic or abort inside invdyn, or an accepted input whose
//! results are not finite where invdyn promises an error instead (issue 14: "no silent
//! non-finite output"). Where a target covers several formats, the first byte picks one
//! and the rest is the text.
#![allow(dead_code)]

use std::path::Path;

use invdyn::dynamics::robot_file::RobotFile;
use invdyn::dynamics::urdf::from_urdf_str;
use invdyn::dynamics::{
    Model, Workspace, forward_dynamics_full, forward_kinematics, inverse_dynamics, mass_matrix, rne,
};
use invdyn::lwpr::{Lwpr, LwprConfig};
use invdyn::sogp::{GpConfig, Gpr, Sogp, Spgp};

/// The state-CSV reader of `invdyn dynamics` (part of the binary, compiled in here).
#[path = "../src/cli"]
#[allow(dead_code, unused_imports, clippy::all)]
mod cli {
    pub mod error;
    pub mod quantity;
    pub mod states;
}

/// A harness: bytes in, a panic only on a bug.
pub type Harness = fn(&[u8]);

/// Every target: its name (the folder of its corpus) and its harness.
pub const TARGETS: &[(&str, Harness)] = &[
    ("robot_file", robot_file),
    ("urdf", urdf),
    ("csv", csv),
    ("learner_config", learner_config),
    ("saved_model", saved_model),
    ("experiment", experiment),
    ("sweep", sweep),
];

fn text(data: &[u8]) -> Option<&str> {
    std::str::from_utf8(data).ok()
}

/// The selector byte and the text after it.
fn split(data: &[u8]) -> Option<(u8, &str)> {
    let (&first, rest) = data.split_first()?;
    Some((first, text(rest)?))
}

fn assert_finite(what: &str, v: &[f64]) {
    assert!(
        v.iter().all(|x| x.is_finite()),
        "{what} accepted but not finite: {v:?}"
    );
}

/// Runs the dynamics of an accepted model at a few states: every result that is `Ok`
/// must be finite.
fn exercise_model(model: &Model) {
    let n = model.dof();
    let mut ws = Workspace::new(model);
    let mut tau = vec![0.0; n];
    let mut qdd_out = vec![0.0; n];
    let mut m = nalgebra::DMatrix::zeros(n, n);
    for scale in [0.0, 0.3, 2.0] {
        let q = vec![scale; n];
        let qd = vec![scale; n];
        let qdd = vec![-scale; n];
        if rne(model, &mut ws, &q, &qd, &qdd, &mut tau).is_ok() {
            assert_finite("rne", &tau);
        }
        if inverse_dynamics(model, &mut ws, &q, &qd, &qdd, &mut tau).is_ok() {
            assert_finite("inverse_dynamics", &tau);
            if forward_dynamics_full(model, &mut ws, &q, &qd, &tau, &mut qdd_out).is_ok() {
                assert_finite("forward_dynamics_full", &qdd_out);
            }
        }
        if mass_matrix(model, &mut ws, &q, &mut m).is_ok() {
            assert_finite("mass_matrix", m.as_slice());
        }
        if let Ok(pose) = forward_kinematics(model, &mut ws, &q) {
            assert_finite("forward_kinematics", pose.translation.vector.as_slice());
        }
    }
}

/// Robot files: byte 0 even = TOML, odd = JSON.
pub fn robot_file(data: &[u8]) {
    let Some((kind, text)) = split(data) else {
        return;
    };
    let file = if kind % 2 == 0 {
        RobotFile::from_toml_str(text, "fuzz.toml")
    } else {
        RobotFile::from_json_str(text, "fuzz.json")
    };
    if let Ok(model) = file.and_then(|f| f.build()) {
        exercise_model(&model);
    }
}

/// URDF text, with the default tip.
pub fn urdf(data: &[u8]) {
    let Some(text) = text(data) else {
        return;
    };
    if let Ok(model) = from_urdf_str(text, None) {
        exercise_model(&model);
    }
}

/// A few samples of a smooth 3 -> 2 map, with one huge target among them.
fn samples() -> Vec<([f64; 3], [f64; 2])> {
    let mut out: Vec<_> = (0..12)
        .map(|k| {
            let t = k as f64 * 0.37;
            (
                [t.sin(), t.cos(), 0.5 * t],
                [t.sin() * t.cos(), 1.0 + 0.1 * t],
            )
        })
        .collect();
    out.insert(5, ([0.2, 0.1, 0.0], [1e200, -1e200]));
    out
}

/// Trains through `update` and checks every accepted prediction is finite.
fn exercise_learner(
    mut update: impl FnMut(&[f64], &[f64]) -> bool,
    mut predict: impl FnMut(&[f64], &mut [f64]) -> bool,
) {
    let mut y = [0.0; 2];
    for (x, t) in samples() {
        let _ = update(&x, &t);
        if predict(&x, &mut y) {
            assert_finite("prediction after update", &y);
        }
    }
}

/// Trains a learner that `$new` built (if it did) through [`exercise_learner`]; `$predict`
/// names its mean prediction (`predict` for LWPR, `predict_mean` for the GPs).
macro_rules! train_new {
    ($new:expr, $predict:ident) => {
        if let Ok(m) = $new {
            let m = std::cell::RefCell::new(m);
            exercise_learner(
                |x, y| m.borrow_mut().update(x, y).is_ok(),
                |x, y| m.borrow_mut().$predict(x, y).is_ok(),
            );
        }
    };
}

/// Exercises a model that `$load` loaded (if it did) through [`exercise_loaded`], then
/// saves it again.
macro_rules! exercise_saved {
    ($load:expr, $predict:ident) => {
        if let Ok(m) = $load {
            let (i, o) = (m.n_in(), m.n_out());
            let m = std::cell::RefCell::new(m);
            exercise_loaded(
                i,
                o,
                |x, y| m.borrow_mut().update(x, y).is_ok(),
                |x, y| m.borrow_mut().$predict(x, y).is_ok(),
            );
            let _ = m.borrow().to_json();
        }
    };
}

/// Learner configurations (TOML): byte 0 % 4 = 0 LWPR, 1 SOGP, 2 SPGP, 3 exact GPR; the
/// learner is built for 3 inputs and 2 outputs and trained on a few samples.
pub fn learner_config(data: &[u8]) {
    let Some((kind, text)) = split(data) else {
        return;
    };
    match kind % 4 {
        0 => {
            let Ok(cfg) = LwprConfig::from_toml_str(text) else {
                return;
            };
            train_new!(Lwpr::new(cfg, 3, 2), predict);
        }
        k => {
            let Ok(cfg) = GpConfig::from_toml_str(text) else {
                return;
            };
            match k {
                1 => train_new!(Sogp::new(cfg, 3, 2), predict_mean),
                2 => train_new!(Spgp::new(cfg, 3, 2), predict_mean),
                _ => train_new!(Gpr::new(cfg, 3, 2), predict_mean),
            }
        }
    }
}

/// Predicts at a point of the right size and, if that works, updates once and predicts
/// again; every accepted prediction must be finite.
fn exercise_loaded(
    n_in: usize,
    n_out: usize,
    mut update: impl FnMut(&[f64], &[f64]) -> bool,
    mut predict: impl FnMut(&[f64], &mut [f64]) -> bool,
) {
    let x = vec![0.1; n_in];
    let t = vec![0.5; n_out];
    let mut y = vec![0.0; n_out];
    if predict(&x, &mut y) {
        assert_finite("prediction of a loaded model", &y);
    }
    let _ = update(&x, &t);
    if predict(&x, &mut y) {
        assert_finite("prediction after loading and updating", &y);
    }
}

/// Saved models (JSON): byte 0 % 4 = 0 LWPR, 1 SOGP, 2 SPGP, 3 exact GPR.
pub fn saved_model(data: &[u8]) {
    let Some((kind, text)) = split(data) else {
        return;
    };
    match kind % 4 {
        0 => exercise_saved!(Lwpr::from_json(text), predict),
        1 => exercise_saved!(Sogp::from_json(text), predict_mean),
        2 => exercise_saved!(Spgp::from_json(text), predict_mean),
        _ => exercise_saved!(Gpr::from_json(text), predict_mean),
    }
}

/// CSV files: byte 0 even = a fit CSV (`invdyn fit`), odd = a state CSV of
/// `invdyn dynamics` (`tau` on the PUMA 560: `q1..q6,qd1..qd6,qdd1..qdd6`), whose rows
/// are then evaluated.
pub fn csv(data: &[u8]) {
    let Some((&kind, rest)) = data.split_first() else {
        return;
    };
    if kind % 2 == 0 {
        if let Ok(table) = invdyn::fit::Table::parse(rest, Path::new("fuzz.csv"))
            && let Ok(split) = table.split(None, Path::new("fuzz.csv"))
        {
            // Every accepted value is finite.
            for r in 0..split.rows() {
                assert_finite("an accepted input row", split.input(r));
                assert_finite("an accepted target row", split.target(r));
            }
        }
        return;
    }
    use cli::quantity::Quantity;
    let exp = cli::states::Expectation {
        layout: Quantity::Tau.input_layout(),
        dof: 6,
        robot: "puma560",
        quantity: "tau",
    };
    let Ok(states) = cli::states::parse(rest, "fuzz.csv".to_string(), &exp) else {
        return;
    };
    let model = Model::load("puma560").expect("shipped robot");
    let mut ws = Workspace::new(&model);
    let mut tau = [0.0; 6];
    for r in 0..states.rows() {
        let row = states.row(r);
        assert_finite("an accepted state row", row);
        if rne(
            &model,
            &mut ws,
            &row[..6],
            &row[6..12],
            &row[12..18],
            &mut tau,
        )
        .is_ok()
        {
            assert_finite("rne of an accepted row", &tau);
        }
    }
}

/// Experiment definitions (TOML): checked whole as `invdyn run --config` does before
/// anything runs (quick mode).
pub fn experiment(data: &[u8]) {
    let Some(text) = text(data) else {
        return;
    };
    let opts = invdyn::experiments::RunOptions {
        quick: true,
        seeds: 1,
        ..Default::default()
    };
    let _ = invdyn::experiments::check(text, &opts);
}

/// A sweep definition (`invdyn sweep FILE`): checked whole as `invdyn sweep` checks it
/// (its keys, its base with `[set]`, the base at every axis' extremes, the plant with
/// the largest errors); an accepted sweep's samples must all be finite. Nothing is
/// simulated.
pub fn sweep(data: &[u8]) {
    let Some(text) = text(data) else {
        return;
    };
    if let Ok(plan) = invdyn::experiments::sweep::SweepPlan::prepare(text, None, true) {
        for s in &plan.samples {
            assert_finite("sweep sample", &s.values);
        }
    }
}
