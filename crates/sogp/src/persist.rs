//! Saving and loading models as JSON (serde; floats round-trip exactly, so a loaded model
//! predicts bit-identically). Priors are not saved: re-attach them after loading.

use std::path::Path;

use serde::Serialize;
use serde::de::DeserializeOwned;

use crate::error::{GpError, Result};

/// Serialises `v` to a JSON string.
pub fn to_json<T: Serialize>(v: &T) -> Result<String> {
    serde_json::to_string(v).map_err(|e| GpError::Serde(e.to_string()))
}

/// Deserialises a JSON string.
pub fn from_json<T: DeserializeOwned>(s: &str) -> Result<T> {
    serde_json::from_str(s).map_err(|e| GpError::Serde(e.to_string()))
}

/// Writes `v` as JSON to `path`.
pub fn save_json<T: Serialize>(v: &T, path: &Path) -> Result<()> {
    let s = to_json(v)?;
    std::fs::write(path, s).map_err(|e| GpError::Io {
        path: path.display().to_string(),
        reason: e.to_string(),
    })
}

/// Reads JSON from `path`.
pub fn load_json<T: DeserializeOwned>(path: &Path) -> Result<T> {
    let s = std::fs::read_to_string(path).map_err(|e| GpError::Io {
        path: path.display().to_string(),
        reason: e.to_string(),
    })?;
    from_json(&s)
}
