//! Saving and loading models as JSON (serde; floats round-trip exactly, so a loaded model
//! predicts bit-identically). Priors are not saved: re-attach them after loading.
//!
//! The models' `to_json` / `save` validate the model first (so nothing saved holds a
//! non-finite number, which JSON would write as `null`), and `from_json` / `load`
//! validate what they read before allocating anything for it; files are written to a
//! temporary name and renamed.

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

/// Writes `text` to `path`: to a temporary file next to it, renamed over `path` (a
/// failed write leaves no partial file behind).
pub fn save_text(text: &str, path: &Path) -> Result<()> {
    let io = |e: std::io::Error| GpError::Io {
        path: path.display().to_string(),
        reason: e.to_string(),
    };
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let tmp = path.with_file_name(format!(".{name}.tmp-{}", std::process::id()));
    if let Err(e) = std::fs::write(&tmp, text).and_then(|()| std::fs::rename(&tmp, path)) {
        let _ = std::fs::remove_file(&tmp);
        return Err(io(e));
    }
    Ok(())
}

/// Reads a text file.
pub fn read_text(path: &Path) -> Result<String> {
    std::fs::read_to_string(path).map_err(|e| GpError::Io {
        path: path.display().to_string(),
        reason: e.to_string(),
    })
}
