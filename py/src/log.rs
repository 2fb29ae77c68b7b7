//! `invdyn.read_log`: an MCAP log written by `invdyn_sim::McapLog` as numpy arrays, with
//! its Metadata records (the `run` records mark the runs' segments).

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use invdyn_sim::log::RUN_METADATA;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList, PyTuple};
use serde_json::{Map, Value};

use crate::convert::out;
use crate::error::{file_not_found, raise};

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

/// One Metadata record: its name and entries.
struct Record {
    name: String,
    entries: BTreeMap<String, String>,
}

/// A run's segment, from a `run` record (see `invdyn_sim::McapLog::mark_run`).
struct Segment {
    label: String,
    index: u64,
    start_s: f64,
    /// The record's other entries.
    rest: BTreeMap<String, String>,
}

/// The whole file: topics in order of first appearance, Metadata records and segments in
/// file order.
struct Decoded {
    topics: Vec<Topic>,
    records: Vec<Record>,
    segments: Vec<Segment>,
}

/// Every Metadata record of the file, in file order (they lie outside chunks, so a scan
/// of the top-level records finds them without decompressing anything). A record's
/// entry `name` is refused: the record's own name is returned under that key.
fn metadata(bytes: &[u8], shown: &str) -> Result<Vec<Record>, String> {
    let reader = mcap::read::LinearReader::new(bytes)
        .map_err(|e| format!("{shown} is not a readable MCAP file: {e}"))?;
    let mut records = Vec::new();
    for r in reader {
        let r = r.map_err(|e| format!("{shown}: cannot read MCAP record: {e}"))?;
        if let mcap::records::Record::Metadata(m) = r {
            if m.metadata.contains_key("name") {
                return Err(format!(
                    "{shown}: metadata record `{}` has an entry `name`, which read_log \
                     uses for the record's name",
                    m.name
                ));
            }
            records.push(Record {
                name: m.name,
                entries: m.metadata,
            });
        }
    }
    Ok(records)
}

/// The segments of the `run` records: each must hold `label`, `index` (an integer) and
/// `start_s` (a finite number of seconds, at least 0).
fn segments(records: &[Record], shown: &str) -> Result<Vec<Segment>, String> {
    let runs = records.iter().filter(|r| r.name == RUN_METADATA);
    runs.enumerate()
        .map(|(k, r)| {
            let bad = |why: String| format!("{shown}: `{RUN_METADATA}` record {k}: {why}");
            let get = |key: &str| {
                r.entries
                    .get(key)
                    .ok_or_else(|| bad(format!("has no `{key}` entry")))
            };
            let label = get("label")?.clone();
            let index = get("index")?;
            let index = index
                .parse::<u64>()
                .map_err(|_| bad(format!("`index` {index:?} is not a non-negative integer")))?;
            let start = get("start_s")?;
            let start_s = start
                .parse::<f64>()
                .ok()
                .filter(|s| s.is_finite() && *s >= 0.0)
                .ok_or_else(|| bad(format!("`start_s` {start:?} is not a time in seconds")))?;
            let rest = r
                .entries
                .iter()
                .filter(|(key, _)| !matches!(key.as_str(), "label" | "index" | "start_s"))
                .map(|(key, v)| (key.clone(), v.clone()))
                .collect();
            Ok(Segment {
                label,
                index,
                start_s,
                rest,
            })
        })
        .collect()
}

/// Reads every message of the file, grouped by topic in order of first appearance, and
/// every Metadata record.
fn decode(path: &Path) -> Result<Decoded, String> {
    let shown = path.display();
    let bytes = std::fs::read(path).map_err(|e| format!("cannot read {shown}: {e}"))?;
    let records = metadata(&bytes, &shown.to_string())?;
    let segments = segments(&records, &shown.to_string())?;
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
    Ok(Decoded {
        topics,
        records,
        segments,
    })
}

/// Reads an MCAP log of JSON messages (as `invdyn_sim::McapLog` writes, its chunks
/// zstd-compressed or not) into `(topics, metadata, segments)`: `topics` is
/// `{topic: {"t": array (N,), field: array (N, k), ...}}` (`null` becomes NaN and a field
/// holding plain numbers becomes an array (N,)); `metadata` is every Metadata record as
/// `{"name": name, **entries}` (strings) in file order; `segments` are the `run` records
/// as `{"name": "run", "label": str, "index": int, "start_s": float, **other entries}`.
/// `invdyn.read_log` wraps the three in an `invdyn.Log`.
#[pyfunction]
pub fn read_log<'py>(py: Python<'py>, path: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyTuple>> {
    let path: PathBuf = crate::convert::path("path", path, "a path (str or os.PathLike)")?;
    if !path.exists() {
        return Err(file_not_found(
            py,
            format!("no log file at {}", path.display()),
            path.display().to_string(),
        ));
    }
    let decoded = py.detach(|| decode(&path)).map_err(raise)?;
    let topics = PyDict::new(py);
    for topic in decoded.topics {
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
        topics.set_item(topic.name, d)?;
    }
    let records = PyList::empty(py);
    for r in decoded.records {
        let d = PyDict::new(py);
        d.set_item("name", r.name)?;
        for (k, v) in r.entries {
            d.set_item(k, v)?;
        }
        records.append(d)?;
    }
    let segments = PyList::empty(py);
    for s in decoded.segments {
        let d = PyDict::new(py);
        d.set_item("name", RUN_METADATA)?;
        d.set_item("label", s.label)?;
        d.set_item("index", s.index)?;
        d.set_item("start_s", s.start_s)?;
        for (k, v) in s.rest {
            d.set_item(k, v)?;
        }
        segments.append(d)?;
    }
    PyTuple::new(
        py,
        [topics.into_any(), records.into_any(), segments.into_any()],
    )
}
