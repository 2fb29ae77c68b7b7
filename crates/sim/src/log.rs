//! Run logs in MCAP, readable by Foxglove Studio, rerun's MCAP importer and the Python
//! `mcap` package.
//!
//! Each channel is a named group of signals (e.g. `/desired` with `q`, `qd`, `qdd`).
//! Messages are JSON objects `{"t": <seconds>, "<field>": [numbers...], ...}` with
//! message encoding `json` and a `jsonschema` schema describing the fields, so every
//! reader decodes them without extra code. Non-finite numbers are written as `null`.
//! Log time is the simulated time in nanoseconds. Chunks are zstd-compressed (every
//! MCAP reader decompresses them: Foxglove, the `mcap` package, `invdyn.read_log`), or
//! left uncompressed with [`LogCompression::None`].
//!
//! One file may hold several runs, one after the other, each a *segment* marked by an
//! MCAP Metadata record (see [`McapLog::write_metadata`] and [`McapLog::mark_run`]).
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

/// How an [`McapLog`] stores its chunks of messages.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum LogCompression {
    /// zstd (the default): run logs are mostly repeated JSON keys and shrink about tenfold.
    #[default]
    Zstd,
    /// Uncompressed chunks, for readers without zstd.
    None,
}

/// The name of the Metadata record that starts a run's segment ([`McapLog::mark_run`]).
pub const RUN_METADATA: &str = "run";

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
        Self::create_with_compression(path, LogCompression::Zstd)
    }

    /// Creates (or truncates) an MCAP file whose chunks are stored as `compression` says.
    pub fn create_with_compression(path: &Path, compression: LogCompression) -> Result<Self> {
        let file =
            File::create(path).map_err(|e| SimError::Log(format!("{}: {e}", path.display())))?;
        Self::with_compression(BufWriter::new(file), compression)
    }
}

impl<W: Write + Seek> McapLog<W> {
    /// Starts a log on any seekable writer (a file, or a `Cursor<Vec<u8>>` in tests), with
    /// zstd-compressed chunks.
    pub fn new(w: W) -> Result<Self> {
        Self::with_compression(w, LogCompression::Zstd)
    }

    /// Starts a log on any seekable writer whose chunks are stored as `compression` says.
    pub fn with_compression(w: W, compression: LogCompression) -> Result<Self> {
        let compression = match compression {
            LogCompression::Zstd => Some(mcap::Compression::Zstd),
            LogCompression::None => None,
        };
        let writer = mcap::WriteOptions::new()
            .compression(compression)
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

    /// Writes an MCAP Metadata record `name` holding the string pairs `entries` (their
    /// order is not kept: MCAP stores a map). The writer closes the current chunk first,
    /// so the record lies between the messages before and after it in the file; readers
    /// also find it through the summary's metadata index.
    ///
    /// The project marks the runs of one log this way: before a run's first message it
    /// writes a record named [`RUN_METADATA`] (`run`) with the keys `label` (the run's
    /// row label), `index` (0, 1, ... in file order) and `start_s` (the log time of the
    /// run's first message, s; the runs of a file follow one another in log time), see
    /// [`McapLog::mark_run`]. `invdyn.read_log` returns every record as
    /// `{"name": name, **entries}` and the `run` records as the log's segments.
    ///
    /// Refuses an empty `name`, an empty or repeated key, and the key `name` (which
    /// `invdyn.read_log` uses for the record's name).
    pub fn write_metadata(&mut self, name: &str, entries: &[(&str, &str)]) -> Result<()> {
        if name.is_empty() {
            return Err(invalid("metadata name", "must not be empty"));
        }
        let mut metadata = BTreeMap::new();
        for (key, value) in entries {
            if key.is_empty() {
                return Err(invalid(
                    "metadata entries",
                    format!("record `{name}` has an empty key"),
                ));
            }
            if *key == "name" {
                return Err(invalid(
                    "metadata entries",
                    format!("record `{name}` has the key `name`, reserved for the record's name"),
                ));
            }
            if metadata
                .insert(key.to_string(), value.to_string())
                .is_some()
            {
                return Err(invalid(
                    "metadata entries",
                    format!("record `{name}` repeats the key `{key}`"),
                ));
            }
        }
        self.writer
            .write_metadata(&mcap::records::Metadata {
                name: name.to_string(),
                metadata,
            })
            .map_err(log_err)
    }

    /// Starts the segment of run number `index` labelled `label`, whose first message has
    /// log time `start_s` seconds: the [`RUN_METADATA`] record of
    /// [`McapLog::write_metadata`], with `index` in decimal and `start_s` formatted so that
    /// it reads back exactly. Refuses an empty label and a negative or non-finite start.
    pub fn mark_run(&mut self, label: &str, index: usize, start_s: f64) -> Result<()> {
        if label.is_empty() {
            return Err(invalid("run label", "must not be empty"));
        }
        if !(start_s.is_finite() && start_s >= 0.0) {
            return Err(invalid(
                "run start",
                format!("{start_s} s for run `{label}`: must be finite and at least 0"),
            ));
        }
        let index = index.to_string();
        let start = format!("{start_s:?}");
        self.write_metadata(
            RUN_METADATA,
            &[("label", label), ("index", &index), ("start_s", &start)],
        )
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
