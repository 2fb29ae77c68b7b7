//! Run logs in MCAP, readable by Foxglove Studio, rerun's MCAP importer and the Python
//! `mcap` package.
//!
//! Each channel is a named group of signals (e.g. `/desired` with `q`, `qd`, `qdd`).
//! Messages are JSON objects `{"t": <seconds>, "<field>": [numbers...], ...}` with
//! message encoding `json` and a `jsonschema` schema describing the fields, so every
//! reader decodes them without extra code. Non-finite numbers are written as `null`.
//! Log time is the simulated time in nanoseconds. Chunks are zstd-compressed (every
//! MCAP reader decompresses them: Foxglove, the `mcap` package, `invdyn.read_log`).
//!
//! Encoding a message reuses one buffer and formats numbers without allocating; after
//! the first messages the only allocations are the MCAP writer's own chunk buffering.
//! Logging is optional: a run that does not create an [`McapLog`] pays nothing.

use std::collections::BTreeMap;
use std::fs::File;
use std::io::{BufWriter, Seek, Write};
use std::path::Path;

use crate::error::{Result, SimError, invalid};

/// Identifies a channel of an [`McapLog`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Channel {
    id: u16,
    index: usize,
    fields: usize,
}

/// An MCAP log being written.
pub struct McapLog<W: Write + Seek> {
    writer: mcap::Writer<W>,
    buf: Vec<u8>,
    field_names: Vec<Vec<String>>,
    sequence: u32,
}

impl<W: Write + Seek> std::fmt::Debug for McapLog<W> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("McapLog")
            .field("channels", &self.field_names.len())
            .field("messages", &self.sequence)
            .finish()
    }
}

fn log_err(e: impl std::fmt::Display) -> SimError {
    SimError::Log(e.to_string())
}

impl McapLog<BufWriter<File>> {
    /// Creates (or truncates) an MCAP file.
    pub fn create(path: &Path) -> Result<Self> {
        let file =
            File::create(path).map_err(|e| SimError::Log(format!("{}: {e}", path.display())))?;
        Self::new(BufWriter::new(file))
    }
}

impl<W: Write + Seek> McapLog<W> {
    /// Starts a log on any seekable writer (a file, or a `Cursor<Vec<u8>>` in tests).
    pub fn new(w: W) -> Result<Self> {
        let writer = mcap::WriteOptions::new()
            .compression(Some(mcap::Compression::Zstd))
            .profile("invdyn")
            .create(w)
            .map_err(log_err)?;
        Ok(Self {
            writer,
            buf: Vec::with_capacity(4096),
            field_names: Vec::new(),
            sequence: 0,
        })
    }

    /// Declares a channel `topic` whose messages carry the named numeric arrays `fields`.
    pub fn add_channel(&mut self, topic: &str, fields: &[&str]) -> Result<Channel> {
        if fields.is_empty()
            || fields
                .iter()
                .any(|f| f.is_empty() || *f == "t" || f.contains('"'))
        {
            return Err(invalid(
                "log fields",
                format!("bad field list {fields:?} for {topic}"),
            ));
        }
        let mut props = String::from(r#"{"t":{"type":"number","description":"simulated time, s"}"#);
        for f in fields {
            props.push_str(&format!(
                r#","{f}":{{"type":"array","items":{{"type":["number","null"]}}}}"#
            ));
        }
        props.push('}');
        let schema = format!(r#"{{"type":"object","title":"{topic}","properties":{props}}}"#);
        let schema_id = self
            .writer
            .add_schema(
                topic.trim_start_matches('/'),
                "jsonschema",
                schema.as_bytes(),
            )
            .map_err(log_err)?;
        let id = self
            .writer
            .add_channel(schema_id, topic, "json", &BTreeMap::new())
            .map_err(log_err)?;
        self.field_names
            .push(fields.iter().map(|s| s.to_string()).collect());
        Ok(Channel {
            id,
            index: self.field_names.len() - 1,
            fields: fields.len(),
        })
    }

    /// Writes one message at simulated time `t` with one slice per declared field.
    pub fn write(&mut self, channel: Channel, t: f64, values: &[&[f64]]) -> Result<()> {
        if values.len() != channel.fields {
            return Err(invalid(
                "log values",
                format!(
                    "{} arrays for a channel with {} fields",
                    values.len(),
                    channel.fields
                ),
            ));
        }
        let names = self
            .field_names
            .get(channel.index)
            .filter(|names| names.len() == channel.fields)
            .ok_or_else(|| invalid("channel", "not from this log"))?;
        self.buf.clear();
        encode(&mut self.buf, t, names, values);
        let ns = (t.max(0.0) * 1e9).round() as u64;
        self.writer
            .write_to_known_channel(
                &mcap::records::MessageHeader {
                    channel_id: channel.id,
                    sequence: self.sequence,
                    log_time: ns,
                    publish_time: ns,
                },
                &self.buf,
            )
            .map_err(log_err)?;
        self.sequence = self.sequence.wrapping_add(1);
        Ok(())
    }

    /// Finishes the file (summary and index); returns the underlying writer's result.
    pub fn finish(mut self) -> Result<()> {
        self.writer.finish().map_err(log_err)?;
        Ok(())
    }

    /// Messages written so far.
    pub fn messages(&self) -> u32 {
        self.sequence
    }
}

/// Encodes one JSON message `{"t": t, names[i]: values[i], ...}` into `buf` (appending;
/// no allocation once `buf` has grown). This is the payload [`McapLog::write`] stores.
pub fn encode(buf: &mut Vec<u8>, t: f64, names: &[String], values: &[&[f64]]) {
    buf.extend_from_slice(b"{\"t\":");
    number(buf, t);
    for (name, vals) in names.iter().zip(values) {
        buf.extend_from_slice(b",\"");
        buf.extend_from_slice(name.as_bytes());
        buf.extend_from_slice(b"\":[");
        for (i, v) in vals.iter().enumerate() {
            if i > 0 {
                buf.push(b',');
            }
            number(buf, *v);
        }
        buf.push(b']');
    }
    buf.push(b'}');
}

fn number(buf: &mut Vec<u8>, v: f64) {
    if v.is_finite() {
        // `{:?}` of f64 is the shortest representation that round-trips; it formats
        // on the stack.
        let _ = write!(buf, "{v:?}");
    } else {
        buf.extend_from_slice(b"null");
    }
}
