//! Per-cycle records of a periodic run, shared by the chapters: decimated traces of one
//! cycle ([`CycleTrace`], the summaries' `signals`) and the RMS joint error of every
//! cycle ([`CycleErrors`]).

use nalgebra::Vector3;
use serde_json::{Map, Value};

/// At most this many samples per trace in the summary's `signals`.
pub(crate) const MAX_SIGNAL_SAMPLES: usize = 2000;

/// One cycle of a periodic trajectory, decimated to at most [`MAX_SIGNAL_SAMPLES`] and
/// indexed by the trajectory's phase (slot `i` is sample `i * stride` of the cycle), so
/// that cycles run from any phase share one time axis.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct CycleTrace {
    n: usize,
    len: usize,
    stride: usize,
    desired: Vec<f64>,
    measured: Vec<f64>,
    /// Desired and actual tool positions, 3 per slot (empty when not recorded).
    path_desired: Vec<f64>,
    path_measured: Vec<f64>,
}

impl CycleTrace {
    /// A trace of a trajectory of `len` samples per cycle and `n` joints.
    pub(crate) fn new(len: usize, n: usize) -> Self {
        let stride = len.div_ceil(MAX_SIGNAL_SAMPLES).max(1);
        let slots = len.div_ceil(stride);
        Self {
            n,
            len,
            stride,
            desired: vec![f64::NAN; slots * n],
            measured: vec![f64::NAN; slots * n],
            path_desired: Vec::new(),
            path_measured: Vec::new(),
        }
    }

    pub(crate) fn slots(&self) -> usize {
        self.len.div_ceil(self.stride)
    }

    /// The slot of the trajectory's sample `index` (any cycle), if it is kept.
    pub(crate) fn slot(&self, index: usize) -> Option<usize> {
        let phase = index % self.len.max(1);
        phase
            .is_multiple_of(self.stride)
            .then_some(phase / self.stride)
    }

    /// Desired and measured joint angles of a slot.
    pub(crate) fn set_joints(&mut self, slot: usize, desired: &[f64], measured: &[f64]) {
        let n = self.n;
        self.desired[slot * n..(slot + 1) * n].copy_from_slice(desired);
        self.measured[slot * n..(slot + 1) * n].copy_from_slice(measured);
    }

    /// Desired and actual tool positions of a slot.
    pub(crate) fn set_path(
        &mut self,
        slot: usize,
        desired: &Vector3<f64>,
        measured: &Vector3<f64>,
    ) {
        if self.path_desired.is_empty() {
            self.path_desired = vec![f64::NAN; 3 * self.slots()];
            self.path_measured = vec![f64::NAN; 3 * self.slots()];
        }
        self.path_desired[3 * slot..3 * slot + 3].copy_from_slice(desired.as_slice());
        self.path_measured[3 * slot..3 * slot + 3].copy_from_slice(measured.as_slice());
    }

    /// Whether `other` covers the same trajectory (same time axis and desired values).
    pub(crate) fn same_axis(&self, other: &Self) -> bool {
        self.len == other.len && self.n == other.n && self.desired == other.desired
    }
}

/// `(N, width)` row-major values as a JSON array of rows.
pub(crate) fn json_rows(data: &[f64], width: usize) -> Value {
    Value::Array(
        data.chunks(width.max(1))
            .map(|r| Value::Array(r.iter().map(|v| json_number(*v)).collect()))
            .collect(),
    )
}

pub(crate) fn json_number(v: f64) -> Value {
    serde_json::Number::from_f64(v).map_or(Value::Null, Value::Number)
}

/// The summary's `signals` of labelled traces of one trajectory (the first trace's;
/// traces of other trajectories are left out): `time`, `joints/desired`,
/// `joints/<label>` and, where recorded, `path/desired`, `path/<label>`.
pub(crate) fn trace_signals(kept: &[(String, CycleTrace)], dt: f64) -> Map<String, Value> {
    let mut s = Map::new();
    let Some((_, first)) = kept.first() else {
        return s;
    };
    let time: Vec<Value> = (0..first.slots())
        .map(|i| json_number((i * first.stride) as f64 * dt))
        .collect();
    s.insert("time".into(), Value::Array(time));
    s.insert("joints/desired".into(), json_rows(&first.desired, first.n));
    if !first.path_desired.is_empty() {
        s.insert("path/desired".into(), json_rows(&first.path_desired, 3));
    }
    for (label, t) in kept.iter().filter(|(_, t)| t.same_axis(first)) {
        s.insert(format!("joints/{label}"), json_rows(&t.measured, t.n));
        if !t.path_measured.is_empty() {
            s.insert(format!("path/{label}"), json_rows(&t.path_measured, 3));
        }
    }
    s
}

/// Per-cycle RMS joint errors, deg: accumulates every tick of a run and closes a cycle
/// every `len` ticks (from the run's first tick; a trailing partial cycle is dropped).
#[derive(Debug, Clone, Default)]
pub(crate) struct CycleErrors {
    len: usize,
    sq: Vec<f64>,
    count: usize,
    /// One entry per complete cycle: the RMS error of every joint, deg.
    pub(crate) cycles: Vec<Vec<f64>>,
}

impl CycleErrors {
    /// Cycles of `len` ticks, `n` joints.
    pub(crate) fn new(len: usize, n: usize) -> Self {
        Self {
            len,
            sq: vec![0.0; n],
            count: 0,
            cycles: Vec::new(),
        }
    }

    /// One tick's desired and measured joint angles.
    pub(crate) fn push(&mut self, desired: &[f64], measured: &[f64]) {
        for ((s, d), m) in self.sq.iter_mut().zip(desired).zip(measured) {
            *s += (d - m).powi(2);
        }
        self.count += 1;
        if self.count == self.len {
            let n = self.len as f64;
            self.cycles.push(
                self.sq
                    .iter()
                    .map(|s| (s / n).sqrt().to_degrees())
                    .collect(),
            );
            self.sq.iter_mut().for_each(|s| *s = 0.0);
            self.count = 0;
        }
    }

    /// The cycles as a JSON array `(C, n)`.
    pub(crate) fn to_json(&self) -> Value {
        Value::Array(
            self.cycles
                .iter()
                .map(|c| Value::Array(c.iter().map(|v| json_number(*v)).collect()))
                .collect(),
        )
    }
}
