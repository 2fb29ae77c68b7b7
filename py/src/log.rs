//! `invdyn.read_log`: an MCAP log written by `invdyn_sim::McapLog` as numpy arrays.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use pyo3::prelude::*;
use pyo3::types::PyDict;
use serde_json::{Map, Value};

use crate::convert::out;
use crate::error::raise;

/// One field of a channel: `width` values per message (`None`: a plain number).
struct Field {
    width: Option<usize>,
    data: Vec<f64>,
}

/// The decoded messages of one topic.
struct Topic {
    name: String,
    t: Vec<f64>,
    fields: BTreeMap<String, Field>,
}

fn number(v: &Value) -> Option<f64> {
    match v {
        Value::Null => Some(f64::NAN),
        Value::Number(n) => n.as_f64(),
        _ => None,
    }
}

impl Topic {
    /// Appends one message `{"t": ..., "<field>": [numbers or null], ...}`; the first
    /// message fixes the fields and their lengths.
    fn push(&mut self, obj: &Map<String, Value>, log_time_ns: u64) -> Result<(), String> {
        let t = match obj.get("t") {
            Some(v) => number(v).ok_or("`t` is not a number")?,
            None => log_time_ns as f64 * 1e-9,
        };
        let first = self.t.is_empty();
        let fields = obj.iter().filter(|(k, _)| k.as_str() != "t");
        if !first && fields.clone().count() != self.fields.len() {
            let got: Vec<&str> = fields.map(|(k, _)| k.as_str()).collect();
            let want: Vec<&str> = self.fields.keys().map(|k| k.as_str()).collect();
            return Err(format!("has fields {got:?}, earlier messages {want:?}"));
        }
        for (name, v) in fields {
            let (width, values): (Option<usize>, Vec<f64>) = match v {
                Value::Array(a) => (
                    Some(a.len()),
                    a.iter().map(number).collect::<Option<_>>().ok_or_else(|| {
                        format!("field `{name}` holds a value that is not a number")
                    })?,
                ),
                other => (
                    None,
                    vec![number(other).ok_or_else(|| {
                        format!("field `{name}` is neither a number nor an array of numbers")
                    })?],
                ),
            };
            if first {
                self.fields.insert(
                    name.clone(),
                    Field {
                        width,
                        data: values,
                    },
                );
                continue;
            }
            let f = self
                .fields
                .get_mut(name)
                .ok_or_else(|| format!("field `{name}` is not in earlier messages"))?;
            if f.width != width {
                let show =
                    |w: Option<usize>| w.map_or("a number".to_string(), |w| format!("{w} values"));
                return Err(format!(
                    "field `{name}` has {}, earlier messages {}",
                    show(width),
                    show(f.width)
                ));
            }
            f.data.extend_from_slice(&values);
        }
        self.t.push(t);
        Ok(())
    }
}

/// Reads every message of the file, grouped by topic in order of first appearance.
fn decode(path: &Path) -> Result<Vec<Topic>, String> {
    let shown = path.display();
    let bytes = std::fs::read(path).map_err(|e| format!("cannot read {shown}: {e}"))?;
    let stream = mcap::MessageStream::new(&bytes)
        .map_err(|e| format!("{shown} is not a readable MCAP file: {e}"))?;
    let mut topics: Vec<Topic> = Vec::new();
    let mut index: BTreeMap<String, usize> = BTreeMap::new();
    for (i, msg) in stream.enumerate() {
        let msg =
            msg.map_err(|e| format!("{shown}: cannot read MCAP record (message {i}): {e}"))?;
        let ch = &msg.channel;
        if ch.message_encoding != "json" {
            return Err(format!(
                "{shown}: channel `{}` has message encoding `{}` (only json is supported)",
                ch.topic, ch.message_encoding
            ));
        }
        let k = *index.entry(ch.topic.clone()).or_insert_with(|| {
            topics.push(Topic {
                name: ch.topic.clone(),
                t: Vec::new(),
                fields: BTreeMap::new(),
            });
            topics.len() - 1
        });
        let topic = &mut topics[k];
        let count = topic.t.len();
        let value: Value = serde_json::from_slice(&msg.data)
            .map_err(|e| format!("{shown}: `{}` message {count}: not JSON: {e}", ch.topic))?;
        let obj = value
            .as_object()
            .ok_or_else(|| format!("{shown}: `{}` message {count}: not a JSON object", ch.topic))?;
        topic
            .push(obj, msg.log_time)
            .map_err(|e| format!("{shown}: `{}` message {count}: {e}", ch.topic))?;
    }
    Ok(topics)
}

/// Reads an MCAP log of JSON messages (as `invdyn_sim::McapLog` writes) into
/// `{topic: {"t": array (N,), field: array (N, k), ...}}`; `null` becomes NaN and a
/// field holding plain numbers becomes an array (N,).
#[pyfunction]
pub fn read_log<'py>(py: Python<'py>, path: PathBuf) -> PyResult<Bound<'py, PyDict>> {
    let topics = py.detach(|| decode(&path)).map_err(raise)?;
    let result = PyDict::new(py);
    for topic in topics {
        let n = topic.t.len();
        let d = PyDict::new(py);
        d.set_item("t", out(py, None, &[n], topic.t)?)?;
        for (name, f) in topic.fields {
            let shape: Vec<usize> = match f.width {
                Some(w) => vec![n, w],
                None => vec![n],
            };
            d.set_item(name, out(py, None, &shape, f.data)?)?;
        }
        result.set_item(topic.name, d)?;
    }
    Ok(result)
}
