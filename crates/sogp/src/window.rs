//! A fixed-capacity ring buffer of the most recent samples (normalised input, residual
//! target, sample id), which online hyperparameter learning optimises on together with
//! the basis vectors. Pushing never allocates; the oldest sample is overwritten.

use serde::{Deserialize, Serialize};

use crate::error::{Result, at_most, invalid_model};

/// The last `capacity` samples.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Window {
    n_in: usize,
    capacity: usize,
    len: usize,
    /// Slot the next sample goes to.
    head: usize,
    x: Vec<f64>,
    y: Vec<f64>,
    id: Vec<u64>,
}

impl Window {
    /// An empty window for `capacity` samples of dimension `n_in`.
    pub fn new(capacity: usize, n_in: usize) -> Self {
        Self {
            n_in,
            capacity,
            len: 0,
            head: 0,
            x: vec![0.0; capacity * n_in],
            y: vec![0.0; capacity],
            id: vec![0; capacity],
        }
    }

    /// Maximum number of samples.
    pub fn capacity(&self) -> usize {
        self.capacity
    }

    /// Samples held.
    pub fn len(&self) -> usize {
        self.len
    }

    /// Whether no sample is held.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// Adds a sample, overwriting the oldest when full (no-op for capacity 0).
    pub fn push(&mut self, x: &[f64], y: f64, id: u64) {
        if self.capacity == 0 {
            return;
        }
        let h = self.head;
        self.x[h * self.n_in..(h + 1) * self.n_in].copy_from_slice(x);
        self.y[h] = y;
        self.id[h] = id;
        self.head = (h + 1) % self.capacity;
        self.len = (self.len + 1).min(self.capacity);
    }

    /// Sample `i` (0 = oldest): input, target, id.
    pub fn get(&self, i: usize) -> (&[f64], f64, u64) {
        let start = (self.head + self.capacity - self.len) % self.capacity.max(1);
        let s = (start + i) % self.capacity;
        (
            &self.x[s * self.n_in..(s + 1) * self.n_in],
            self.y[s],
            self.id[s],
        )
    }

    /// The slot the next [`Window::push`] overwrites and the state it changes: `(x, y,
    /// id, head, len)` (for undoing a push; `None` for capacity 0, where push does
    /// nothing).
    pub(crate) fn next_slot(&self) -> Option<(&[f64], f64, u64, usize, usize)> {
        if self.capacity == 0 {
            return None;
        }
        let h = self.head;
        Some((
            &self.x[h * self.n_in..(h + 1) * self.n_in],
            self.y[h],
            self.id[h],
            self.head,
            self.len,
        ))
    }

    /// Undoes the last [`Window::push`] with what [`Window::next_slot`] returned before
    /// it (the overwritten sample is restored bit for bit).
    pub(crate) fn undo_push(&mut self, x: &[f64], y: f64, id: u64, head: usize, len: usize) {
        if self.capacity == 0 {
            return;
        }
        self.x[head * self.n_in..(head + 1) * self.n_in].copy_from_slice(x);
        self.y[head] = y;
        self.id[head] = id;
        self.head = head;
        self.len = len;
    }

    /// Checks a loaded window: `n_in` inputs, `capacity` samples, consistent lengths
    /// and counts, every value finite and at most `limit` in magnitude.
    pub(crate) fn validate(
        &self,
        path: &str,
        n_in: usize,
        capacity: usize,
        limit: f64,
    ) -> Result<()> {
        let f = |field: &str| format!("{path}.{field}");
        if self.n_in != n_in {
            return Err(invalid_model(
                f("n_in"),
                format!("is {}, expected {n_in}", self.n_in),
            ));
        }
        if self.capacity != capacity {
            return Err(invalid_model(
                f("capacity"),
                format!("is {}, expected {capacity}", self.capacity),
            ));
        }
        if self.len > capacity {
            return Err(invalid_model(
                f("len"),
                format!("{} samples exceed the capacity {capacity}", self.len),
            ));
        }
        if self.head >= capacity.max(1) {
            return Err(invalid_model(
                f("head"),
                format!("{} is not a slot of a window of {capacity}", self.head),
            ));
        }
        let Some(nx) = capacity.checked_mul(n_in) else {
            return Err(invalid_model(f("capacity"), "capacity x n_in overflows"));
        };
        for (field, got, expected) in [
            ("x", self.x.len(), nx),
            ("y", self.y.len(), capacity),
            ("id", self.id.len(), capacity),
        ] {
            if got != expected {
                return Err(invalid_model(
                    f(field),
                    format!("has {got} values, expected {expected}"),
                ));
            }
        }
        for (field, v) in [("x", &self.x), ("y", &self.y)] {
            if let Some(i) = v.iter().position(|a| !at_most(a.abs(), limit)) {
                return Err(invalid_model(
                    format!("{path}.{field}[{i}]"),
                    format!("{} is not finite or above {limit:e}", v[i]),
                ));
            }
        }
        Ok(())
    }

    /// Forgets every sample.
    pub fn clear(&mut self) {
        self.len = 0;
        self.head = 0;
    }
}
