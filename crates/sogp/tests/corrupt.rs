//! Corrupted saved models, systematically: from a trained SOGP, SPGP and exact GP
//! (mid-learning, so that every part of the state is populated), every array field
//! loses its first or last element, every numeric field (the first elements and the
//! last of every array) becomes `NaN`, `-1`, `0`, `1e309` or `1e300` (as text), and
//! neighbouring fields of every object swap their values. Loading each must either
//! fail with an error or give a model whose `predict`, `update`, `learn_step` and
//! `to_json` work without a panic (predictions finite or an error; updates succeed or
//! are refused). The campaign of issue 14 found 16 panics on 1,000 such files.

mod common;

use std::panic::{AssertUnwindSafe, catch_unwind};

use common::{Rng, f2};
use invdyn_sogp::{GpConfig, Gpr, Sogp, Spgp};
use nalgebra::DMatrix;
use serde_json::Value;

/// The operations a loaded model must survive.
trait Model: Sized {
    fn from_json(s: &str) -> Result<Self, invdyn_sogp::GpError>;
    fn to_json(&self) -> Result<String, invdyn_sogp::GpError>;
    fn predict(&self, x: &[f64], m: &mut [f64], v: &mut [f64]) -> invdyn_sogp::Result<()>;
    fn update(&mut self, x: &[f64], y: &[f64]) -> invdyn_sogp::Result<()>;
    fn learn(&mut self);
}

macro_rules! model {
    ($t:ty, $learn:expr) => {
        impl Model for $t {
            fn from_json(s: &str) -> Result<Self, invdyn_sogp::GpError> {
                <$t>::from_json(s)
            }
            fn to_json(&self) -> Result<String, invdyn_sogp::GpError> {
                <$t>::to_json(self)
            }
            fn predict(&self, x: &[f64], m: &mut [f64], v: &mut [f64]) -> invdyn_sogp::Result<()> {
                <$t>::predict(self, x, m, v)
            }
            fn update(&mut self, x: &[f64], y: &[f64]) -> invdyn_sogp::Result<()> {
                <$t>::update(self, x, y)
            }
            fn learn(&mut self) {
                let f: fn(&mut $t) = $learn;
                f(self)
            }
        }
    };
}
model!(Sogp, |m| {
    m.learn_step();
});
model!(Spgp, |m| {
    m.learn_step();
});
model!(Gpr, |_| {});

/// Every path (as a list of keys / indices) to an array and to a number in `v`; of
/// long arrays only the first three and the last element are visited.
fn paths(v: &Value, at: &mut Vec<Step>, arrays: &mut Vec<Vec<Step>>, numbers: &mut Vec<Vec<Step>>) {
    match v {
        Value::Array(a) => {
            arrays.push(at.clone());
            let n = a.len();
            for (i, e) in a.iter().enumerate() {
                if i < 3 || i + 1 == n {
                    at.push(Step::Index(i));
                    paths(e, at, arrays, numbers);
                    at.pop();
                }
            }
        }
        Value::Object(o) => {
            for (k, e) in o {
                at.push(Step::Key(k.clone()));
                paths(e, at, arrays, numbers);
                at.pop();
            }
        }
        Value::Number(_) => numbers.push(at.clone()),
        _ => {}
    }
}

#[derive(Clone, Debug)]
enum Step {
    Key(String),
    Index(usize),
}

fn at<'a>(v: &'a mut Value, path: &[Step]) -> &'a mut Value {
    path.iter().fold(v, |v, s| match s {
        Step::Key(k) => &mut v[k.as_str()],
        Step::Index(i) => &mut v[*i],
    })
}

/// Every object in `v` with its path.
fn objects(v: &Value, here: &mut Vec<Step>, out: &mut Vec<(Vec<Step>, Vec<String>)>) {
    match v {
        Value::Object(o) => {
            out.push((here.clone(), o.keys().cloned().collect()));
            for (k, e) in o {
                here.push(Step::Key(k.clone()));
                objects(e, here, out);
                here.pop();
            }
        }
        Value::Array(a) => {
            for (i, e) in a.iter().enumerate().take(3) {
                here.push(Step::Index(i));
                objects(e, here, out);
                here.pop();
            }
        }
        _ => {}
    }
}

/// All corrupted versions of `json`, as text.
fn corruptions(json: &str) -> Vec<(String, String)> {
    let base: Value = serde_json::from_str(json).unwrap();
    let (mut arrays, mut numbers) = (Vec::new(), Vec::new());
    paths(&base, &mut Vec::new(), &mut arrays, &mut numbers);
    let mut out = Vec::new();
    for p in &arrays {
        for first in [false, true] {
            let mut v = base.clone();
            if let Value::Array(a) = at(&mut v, p)
                && !a.is_empty()
            {
                if first {
                    a.remove(0);
                } else {
                    a.pop();
                }
                out.push((
                    format!("drop {} of {p:?}", if first { "first" } else { "last" }),
                    v.to_string(),
                ));
            }
        }
    }
    const MARK: &str = "\"@@corrupt@@\"";
    for p in &numbers {
        for text in ["NaN", "-1", "0", "1e309", "1e300", "18446744073709551615"] {
            let mut v = base.clone();
            *at(&mut v, p) = Value::String("@@corrupt@@".into());
            out.push((format!("{p:?} = {text}"), v.to_string().replace(MARK, text)));
        }
    }
    let mut objs = Vec::new();
    objects(&base, &mut Vec::new(), &mut objs);
    for (p, keys) in &objs {
        for w in keys.windows(2) {
            let mut v = base.clone();
            let o = at(&mut v, p);
            let a = o[w[0].as_str()].take();
            let b = std::mem::replace(&mut o[w[1].as_str()], a);
            o[w[0].as_str()] = b;
            out.push((
                format!("swap {} and {} in {p:?}", w[0], w[1]),
                v.to_string(),
            ));
        }
    }
    out
}

/// Loads every corruption of `json`; returns (loaded, refused).
fn campaign<M: Model>(name: &str, json: &str, n_in: usize, n_out: usize) -> (usize, usize) {
    let cases = corruptions(json);
    assert!(cases.len() > 300, "{name}: only {} cases", cases.len());
    let (mut loaded, mut refused) = (0, 0);
    let mut panics = Vec::new();
    let mut bad_predictions = Vec::new();
    for (what, text) in &cases {
        let r = catch_unwind(AssertUnwindSafe(|| {
            let Ok(mut m) = M::from_json(text) else {
                return (false, true);
            };
            let mut rng = Rng::new(3);
            let (mut mean, mut var) = (vec![0.0; n_out], vec![0.0; n_out]);
            let mut finite = true;
            for _ in 0..3 {
                let x: Vec<f64> = (0..n_in).map(|_| rng.uniform(-2.0, 2.0)).collect();
                match m.predict(&x, &mut mean, &mut var) {
                    Ok(()) => finite &= mean.iter().chain(&var).all(|v| v.is_finite()),
                    Err(_) => finite = false,
                }
                let y: Vec<f64> = (0..n_out)
                    .map(|j| f2(&[x[0], x[n_in - 1]]) + j as f64)
                    .collect();
                if let Err(e) = m.update(&x, &y) {
                    assert!(
                        e.refusal_reason().is_some(),
                        "update failed without refusing: {e}"
                    );
                }
                m.learn();
                let _ = m.to_json();
            }
            (finite, false)
        }));
        match r {
            Ok((_, true)) => refused += 1,
            Ok((finite, false)) => {
                loaded += 1;
                if !finite {
                    bad_predictions.push(what.clone());
                }
            }
            Err(e) => {
                let msg = e
                    .downcast_ref::<String>()
                    .cloned()
                    .or_else(|| e.downcast_ref::<&str>().map(|s| s.to_string()))
                    .unwrap_or_default();
                panics.push(format!("{what}: {msg}"));
            }
        }
    }
    assert!(
        panics.is_empty(),
        "{name}: {} of {} corrupted models panicked:\n{}",
        panics.len(),
        cases.len(),
        panics[..panics.len().min(20)].join("\n")
    );
    assert!(
        bad_predictions.is_empty(),
        "{name}: loaded models without finite predictions:\n{}",
        bad_predictions[..bad_predictions.len().min(20)].join("\n")
    );
    // The uncorrupted model loads; most corruptions are refused.
    assert!(M::from_json(json).is_ok());
    assert!(
        refused > cases.len() / 2,
        "{name}: {refused} of {} refused",
        cases.len()
    );
    (loaded, refused)
}

fn batch(n: usize, seed: u64) -> (DMatrix<f64>, DMatrix<f64>) {
    let mut rng = Rng::new(seed);
    let x = DMatrix::from_fn(n, 2, |_, _| rng.uniform(-2.0, 2.0));
    let y = DMatrix::from_fn(n, 2, |i, j| {
        f2(&[x[(i, 0)], x[(i, 1)]]) * (j as f64 + 1.0) + 0.05 * rng.normal()
    });
    (x, y)
}

fn stream<M: Model>(m: &mut M, n: usize, seed: u64) {
    let mut rng = Rng::new(seed);
    for i in 0..n {
        let x = [rng.uniform(-2.0, 2.0), rng.uniform(-2.0, 2.0)];
        m.update(&x, &[f2(&x), 2.0 * f2(&x)]).unwrap();
        if i % 2 == 0 {
            m.learn();
        }
    }
}

#[test]
fn corrupted_sogp_models_never_panic() {
    let cfg = GpConfig {
        capacity: Some(6),
        window: Some(8),
        max_iterations: 30,
        rebuild_every: 17,
        norm_out: Some(vec![2.0, 3.0]),
        ..GpConfig::default()
    };
    let mut m = Sogp::new(cfg, 2, 2).unwrap();
    stream(&mut m, 40, 1);
    assert!(m.stats().outputs.iter().all(|o| o.basis_vectors == 6));
    let (loaded, refused) = campaign::<Sogp>("sogp", &m.to_json().unwrap(), 2, 2);
    println!("sogp: {loaded} loaded, {refused} refused");
    // Without learning (no learners) and with the exact objective.
    for cfg in [
        GpConfig {
            capacity: Some(5),
            window: Some(4),
            optimise: false,
            ..GpConfig::default()
        },
        GpConfig {
            capacity: Some(4),
            window: Some(6),
            learn_objective: invdyn_sogp::LearnObjective::Exact,
            ..GpConfig::default()
        },
    ] {
        let mut m = Sogp::new(cfg, 2, 2).unwrap();
        stream(&mut m, 25, 2);
        campaign::<Sogp>("sogp (2)", &m.to_json().unwrap(), 2, 2);
    }
}

#[test]
fn corrupted_spgp_models_never_panic() {
    let cfg = GpConfig {
        capacity: Some(5),
        window: Some(30),
        max_iterations: 20,
        ..GpConfig::default()
    };
    let (x, y) = batch(25, 4);
    let mut m = Spgp::new(cfg.clone(), 2, 2).unwrap();
    m.fit(&x, &y).unwrap();
    stream(&mut m, 15, 5);
    assert!(m.stats().outputs.iter().all(|o| o.pseudo_inputs == 5));
    let (loaded, refused) = campaign::<Spgp>("spgp", &m.to_json().unwrap(), 2, 2);
    println!("spgp: {loaded} loaded, {refused} refused");
    // Incremental from empty: pseudo-inputs still being added.
    let mut m = Spgp::new(cfg, 2, 2).unwrap();
    stream(&mut m, 3, 6);
    campaign::<Spgp>("spgp (incremental)", &m.to_json().unwrap(), 2, 2);
}

#[test]
fn corrupted_exact_gp_models_never_panic() {
    let cfg = GpConfig {
        capacity: Some(12),
        max_iterations: 10,
        ..GpConfig::default()
    };
    let (x, y) = batch(6, 7);
    let mut m = Gpr::new(cfg, 2, 2).unwrap();
    m.fit(&x, &y).unwrap();
    stream(&mut m, 2, 8);
    let (loaded, refused) = campaign::<Gpr>("gpr", &m.to_json().unwrap(), 2, 2);
    println!("gpr: {loaded} loaded, {refused} refused");
}

/// The reproducer: `norm_out` loses an element; the load used to succeed and
/// `predict` then panicked with an index out of bounds.
#[test]
fn a_norm_out_that_lost_an_element_is_refused_naming_it() {
    let cfg = GpConfig {
        capacity: Some(5),
        norm_out: Some(vec![2.0, 3.0]),
        ..GpConfig::default()
    };
    let (x, y) = batch(20, 9);
    let mut s = Sogp::new(cfg.clone(), 2, 2).unwrap();
    s.fit(&x, &y).unwrap();
    let mut p = Spgp::new(cfg.clone(), 2, 2).unwrap();
    p.fit(&x, &y).unwrap();
    let mut g = Gpr::new(cfg, 2, 2).unwrap();
    g.fit(&x, &y).unwrap();
    let cut = |json: String| {
        let mut v: Value = serde_json::from_str(&json).unwrap();
        v["front"]["norm"]["norm_out"].as_array_mut().unwrap().pop();
        v.to_string()
    };
    let errs = [
        Sogp::from_json(&cut(s.to_json().unwrap())).unwrap_err(),
        Spgp::from_json(&cut(p.to_json().unwrap())).unwrap_err(),
        Gpr::from_json(&cut(g.to_json().unwrap())).unwrap_err(),
    ];
    for e in errs {
        let msg = e.to_string();
        assert!(msg.contains("front.norm.norm_out"), "{msg}");
        assert!(msg.contains("has 1 values, expected 2"), "{msg}");
    }
}
