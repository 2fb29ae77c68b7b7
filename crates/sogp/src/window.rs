//! A fixed-capacity ring buffer of the most recent samples (normalised input, residual
//! target, sample id), which online hyperparameter learning optimises on together with
//! the basis vectors. Pushing never allocates; the oldest sample is overwritten.

use serde::{Deserialize, Serialize};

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

    /// Forgets every sample.
    pub fn clear(&mut self) {
        self.len = 0;
        self.head = 0;
    }
}
