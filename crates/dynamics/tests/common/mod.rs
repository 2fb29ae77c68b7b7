//! Helpers of the integration tests: locating and reading the reference data in
//! `tests/data/` (provenance in `tests/data/README.md`).
#![allow(dead_code)]

use std::path::PathBuf;

use serde_json::Value;

/// `tests/data/` of this crate: the independent reference values.
pub fn data_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/data")
}

/// Parses one JSON file of `tests/data/`.
pub fn read_json(name: &str) -> Value {
    let path = data_dir().join(name);
    let text = std::fs::read_to_string(&path)
        .unwrap_or_else(|e| panic!("cannot read {}: {e}", path.display()));
    serde_json::from_str(&text).expect("reference JSON parses")
}

/// A JSON array of numbers as a vector.
pub fn vecf(v: &Value) -> Vec<f64> {
    v.as_array()
        .expect("array")
        .iter()
        .map(|x| x.as_f64().expect("number"))
        .collect()
}

/// A JSON array of arrays as a row-major matrix.
pub fn matf(v: &Value) -> Vec<Vec<f64>> {
    v.as_array().expect("array").iter().map(vecf).collect()
}

/// Asserts `|got - want| <= abs + rel |want|` element-wise with a helpful message.
pub fn assert_close(what: &str, got: &[f64], want: &[f64], abs: f64, rel: f64) {
    assert_eq!(got.len(), want.len(), "{what}: length");
    for (i, (g, w)) in got.iter().zip(want).enumerate() {
        let tol = abs + rel * w.abs();
        assert!(
            (g - w).abs() <= tol,
            "{what}[{i}]: got {g:.17e}, want {w:.17e} (diff {:e} > tol {tol:e})",
            (g - w).abs()
        );
    }
}
