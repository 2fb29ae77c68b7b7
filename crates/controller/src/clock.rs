//! Clocks for per-tick compute budgets: a wall clock for real loops and a deterministic
//! cost-model clock for reproducible experiments.
//!
//! The controller reads [`Clock::now_ns`] to know how much of the tick is left and calls
//! [`Clock::charge`] after each operation. A wall clock ignores the charges (time passes
//! by itself); the cost-model clock advances only by them, by a configured cost per kind
//! of operation, so a run's scheduling decisions, and hence its results, are bit for bit
//! the same on any machine.

use std::time::Instant;

use serde::{Deserialize, Serialize};

/// The kinds of operations a tick performs.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Operation {
    /// The control law itself (model prediction, feedback).
    Control,
    /// One learner update with one sample.
    Update,
    /// One step of background work (hyperparameter optimisation).
    Background,
}

/// A source of time for budgets.
pub trait Clock: Send {
    /// Current time, ns (arbitrary origin).
    fn now_ns(&mut self) -> u64;
    /// Records that `op` was just performed.
    fn charge(&mut self, op: Operation);
    /// Whether the clock is deterministic (a cost model).
    fn is_deterministic(&self) -> bool;
    /// The cost of `op`, if the clock knows it in advance (a cost model does); a wall
    /// clock learns costs by measuring them.
    fn expected_ns(&self, _op: Operation) -> Option<u64> {
        None
    }
}

/// Real elapsed time (`std::time::Instant`).
#[derive(Debug, Clone)]
pub struct WallClock {
    origin: Instant,
}

impl Default for WallClock {
    fn default() -> Self {
        Self {
            origin: Instant::now(),
        }
    }
}

impl Clock for WallClock {
    fn now_ns(&mut self) -> u64 {
        self.origin.elapsed().as_nanos() as u64
    }
    fn charge(&mut self, _op: Operation) {}
    fn is_deterministic(&self) -> bool {
        false
    }
}

/// Costs of the operations for a [`CostClock`], ns.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Costs {
    /// Cost of the control law.
    pub control_ns: u64,
    /// Cost of one learner update.
    pub update_ns: u64,
    /// Cost of one background step.
    pub background_ns: u64,
}

impl Default for Costs {
    fn default() -> Self {
        Self {
            control_ns: 20_000,
            update_ns: 50_000,
            background_ns: 200_000,
        }
    }
}

/// A deterministic clock that advances only by the configured cost of each operation.
#[derive(Debug, Clone, Default)]
pub struct CostClock {
    now: u64,
    costs: Costs,
}

impl CostClock {
    /// A cost-model clock starting at zero.
    pub fn new(costs: Costs) -> Self {
        Self { now: 0, costs }
    }

    /// The configured costs.
    pub fn costs(&self) -> &Costs {
        &self.costs
    }

    /// Moves the clock forward by `ns` (e.g. to the start of the next tick).
    pub fn advance(&mut self, ns: u64) {
        self.now += ns;
    }
}

impl Clock for CostClock {
    fn now_ns(&mut self) -> u64 {
        self.now
    }
    fn charge(&mut self, op: Operation) {
        self.now += match op {
            Operation::Control => self.costs.control_ns,
            Operation::Update => self.costs.update_ns,
            Operation::Background => self.costs.background_ns,
        };
    }
    fn is_deterministic(&self) -> bool {
        true
    }
    fn expected_ns(&self, op: Operation) -> Option<u64> {
        Some(match op {
            Operation::Control => self.costs.control_ns,
            Operation::Update => self.costs.update_ns,
            Operation::Background => self.costs.background_ns,
        })
    }
}
