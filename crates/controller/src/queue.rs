//! A bounded FIFO of training samples `(x, y)` with storage fixed at construction.

/// Fixed-capacity ring buffer of samples; pushing into a full queue drops the oldest.
#[derive(Debug, Clone)]
pub struct SampleQueue {
    x_dim: usize,
    y_dim: usize,
    capacity: usize,
    x: Vec<f64>,
    y: Vec<f64>,
    head: usize,
    len: usize,
}

impl SampleQueue {
    /// A queue for `capacity` samples of `x_dim` inputs and `y_dim` outputs.
    pub fn new(capacity: usize, x_dim: usize, y_dim: usize) -> Self {
        let capacity = capacity.max(1);
        Self {
            x_dim,
            y_dim,
            capacity,
            x: vec![0.0; capacity * x_dim],
            y: vec![0.0; capacity * y_dim],
            head: 0,
            len: 0,
        }
    }

    /// Samples waiting.
    pub fn len(&self) -> usize {
        self.len
    }

    /// True when no sample waits.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// Capacity.
    pub fn capacity(&self) -> usize {
        self.capacity
    }

    /// Appends a sample; returns `true` if the oldest sample had to be dropped.
    pub fn push(&mut self, x: &[f64], y: &[f64]) -> bool {
        let dropped = self.len == self.capacity;
        if dropped {
            self.head = (self.head + 1) % self.capacity;
            self.len -= 1;
        }
        let slot = (self.head + self.len) % self.capacity;
        self.x[slot * self.x_dim..(slot + 1) * self.x_dim].copy_from_slice(x);
        self.y[slot * self.y_dim..(slot + 1) * self.y_dim].copy_from_slice(y);
        self.len += 1;
        dropped
    }

    /// The oldest sample, if any.
    pub fn front(&self) -> Option<(&[f64], &[f64])> {
        (self.len > 0).then(|| {
            let s = self.head;
            (
                &self.x[s * self.x_dim..(s + 1) * self.x_dim],
                &self.y[s * self.y_dim..(s + 1) * self.y_dim],
            )
        })
    }

    /// Removes the oldest sample.
    pub fn pop(&mut self) {
        if self.len > 0 {
            self.head = (self.head + 1) % self.capacity;
            self.len -= 1;
        }
    }

    /// Removes every sample.
    pub fn clear(&mut self) {
        self.len = 0;
        self.head = 0;
    }
}
