//! Preallocated scratch memory behind a mutex, so that `predict(&self)` can be
//! allocation-free and the model still `Sync`. Uncontended locking costs a few
//! nanoseconds; concurrent predictions on one model take turns.

use std::sync::{Mutex, MutexGuard};

/// A buffer of `f64` sized at construction.
#[derive(Debug, Default)]
pub(crate) struct Scratch(Mutex<Vec<f64>>);

impl Scratch {
    /// A zeroed buffer of `len` values.
    pub fn new(len: usize) -> Self {
        Self(Mutex::new(vec![0.0; len]))
    }

    fn guard(&self) -> MutexGuard<'_, Vec<f64>> {
        self.0.lock().unwrap_or_else(|e| e.into_inner())
    }

    /// Runs `f` on the first `len` values (the buffer grows, allocating, only if it was
    /// made too small, e.g. by deserialisation without a resize).
    pub fn with<R>(&self, len: usize, f: impl FnOnce(&mut [f64]) -> R) -> R {
        let mut g = self.guard();
        if g.len() < len {
            g.resize(len, 0.0);
        }
        f(&mut g[..len])
    }

    /// The first `len` values, through `&mut self` (no locking).
    pub fn get_mut(&mut self, len: usize) -> &mut [f64] {
        let v = self.0.get_mut().unwrap_or_else(|e| e.into_inner());
        if v.len() < len {
            v.resize(len, 0.0);
        }
        &mut v[..len]
    }

    /// Makes the buffer at least `len` long.
    pub fn ensure(&mut self, len: usize) {
        let _ = self.get_mut(len);
    }

    /// Current length.
    pub fn len(&self) -> usize {
        self.guard().len()
    }
}

impl Clone for Scratch {
    fn clone(&self) -> Self {
        Self::new(self.len())
    }
}
