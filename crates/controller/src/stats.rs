//! Per-tick latency statistics and scheduling counters, recorded without allocation.

use serde::{Deserialize, Serialize};

/// Resolution of the latency histogram, ns.
const BIN_NS: u64 = 100;
/// Histogram range: latencies up to 20 ms are binned at 0.1 us; longer ones count in the
/// last bin (the maximum is kept exactly).
const BINS: usize = 200_000;

/// A latency histogram with fixed bins (allocated once).
#[derive(Debug, Clone)]
pub struct Latency {
    bins: Vec<u32>,
    count: u64,
    max_ns: u64,
    sum_ns: u128,
}

impl Default for Latency {
    fn default() -> Self {
        Self {
            bins: vec![0; BINS],
            count: 0,
            max_ns: 0,
            sum_ns: 0,
        }
    }
}

impl Latency {
    /// Records one latency.
    #[inline]
    pub fn record(&mut self, ns: u64) {
        let b = ((ns / BIN_NS) as usize).min(BINS - 1);
        self.bins[b] = self.bins[b].saturating_add(1);
        self.count += 1;
        self.max_ns = self.max_ns.max(ns);
        self.sum_ns += ns as u128;
    }

    /// Number of samples.
    pub fn count(&self) -> u64 {
        self.count
    }

    /// The `p`-quantile (0..=1) in ns, at the bin resolution (upper bin edge, capped by
    /// the exact maximum).
    pub fn quantile_ns(&self, p: f64) -> u64 {
        if self.count == 0 {
            return 0;
        }
        let rank = ((p.clamp(0.0, 1.0) * self.count as f64).ceil() as u64).max(1);
        let mut seen = 0u64;
        for (i, &c) in self.bins.iter().enumerate() {
            seen += c as u64;
            if seen >= rank {
                return ((i as u64 + 1) * BIN_NS).min(self.max_ns);
            }
        }
        self.max_ns
    }

    /// Largest latency, ns.
    pub fn max_ns(&self) -> u64 {
        self.max_ns
    }

    /// Mean latency, ns.
    pub fn mean_ns(&self) -> f64 {
        if self.count == 0 {
            0.0
        } else {
            self.sum_ns as f64 / self.count as f64
        }
    }

    /// Forgets everything.
    pub fn clear(&mut self) {
        self.bins.fill(0);
        self.count = 0;
        self.max_ns = 0;
        self.sum_ns = 0;
    }
}

/// Counters of what the scheduler did.
///
/// Training samples are accounted for exactly: every sample that enters the queue
/// (`samples_enqueued`) is eventually learned (`samples_learned`), refused by the
/// learner (`refused`), dropped (`samples_dropped`) or still waiting in the queue.
/// Deferrals are events, not samples: `samples_deferred` counts the ticks in which a
/// due update did not fit the budget and its sample stayed queued. Background
/// (hyperparameter) steps have their own three counters, so that a learner whose
/// background work never fits does not hide, or fake, a backlog of samples.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct Counters {
    /// Ticks run.
    pub ticks: u64,
    /// Ticks whose total work exceeded the period (by the clock in use).
    pub overruns: u64,
    /// Training samples that entered the queue (inside the envelope).
    #[serde(default)]
    pub samples_enqueued: u64,
    /// Training samples the learner learned (refused samples are counted in `refused`).
    #[serde(default)]
    pub samples_learned: u64,
    /// Ticks in which a due learner update did not fit the tick's budget and its sample
    /// stayed queued for a later tick (`OverrunPolicy::Defer`).
    #[serde(default)]
    pub samples_deferred: u64,
    /// Training samples discarded: the queue was full (the oldest goes), or a due update
    /// did not fit under `OverrunPolicy::Drop`.
    #[serde(default)]
    pub samples_dropped: u64,
    /// Background (hyperparameter) steps run.
    pub background_steps: u64,
    /// Ticks in which a due background step did not fit and was kept for later.
    #[serde(default)]
    pub background_deferred: u64,
    /// Due background steps skipped because they did not fit (`OverrunPolicy::Drop`).
    #[serde(default)]
    pub background_dropped: u64,
    /// Ticks where the learned output was unusable (non-finite or out of range) and the
    /// fallback was used.
    pub fallbacks: u64,
    /// Ticks where the command was saturated at a limit.
    pub saturated: u64,
    /// Adaptive-law updates whose parameter estimate was physically invalid and refused.
    pub rejected_estimates: u64,
    /// Training samples outside the schedule's envelope, not learned.
    pub outside_envelope: u64,
    /// Training samples the learner refused (non-finite results, outliers), not learned.
    pub refused: u64,
    /// Ticks whose model output was blended with the prior by the learner's confidence
    /// (see [`crate::blend`]).
    #[serde(default)]
    pub blended_ticks: u64,
    /// Sum over blended ticks of the mean (over joints) weight of the learner, in
    /// `[0, 1]` per tick: divided by `blended_ticks`, the mean learner weight.
    #[serde(default)]
    pub blend_weight_sum: f64,
    /// Blended ticks in which some joint's learner weight was below 0.5 (the prior
    /// dominated there).
    #[serde(default)]
    pub prior_dominated_ticks: u64,
}

impl Counters {
    /// Mean learner weight over the blended ticks; `None` when none was blended.
    pub fn mean_blend_weight(&self) -> Option<f64> {
        (self.blended_ticks > 0).then(|| self.blend_weight_sum / self.blended_ticks as f64)
    }

    /// Samples that entered the queue and were neither learned nor refused by the
    /// learner (dropped, or still queued): the scheduler's backlog and losses.
    pub fn samples_not_learned(&self) -> u64 {
        self.samples_enqueued
            .saturating_sub(self.samples_learned + self.refused)
    }
}

/// The summary of a run's ticks, as written into an experiment's JSON summary under
/// `ticks` (times by the clock in use).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct TickReport {
    /// Median tick latency, us.
    pub p50_us: f64,
    /// 99th percentile, us.
    pub p99_us: f64,
    /// Maximum, us.
    pub max_us: f64,
    /// Mean, us.
    pub mean_us: f64,
    /// Ticks over the period.
    pub overruns: u64,
    /// Training samples that entered the queue.
    #[serde(default)]
    pub samples_enqueued: u64,
    /// Training samples learned.
    #[serde(default)]
    pub samples_learned: u64,
    /// Ticks in which a due sample update was deferred.
    #[serde(default)]
    pub samples_deferred: u64,
    /// Training samples dropped (queue full, or the drop policy).
    #[serde(default)]
    pub samples_dropped: u64,
    /// Background steps run.
    #[serde(default)]
    pub background_steps: u64,
    /// Ticks in which a due background step was deferred.
    #[serde(default)]
    pub background_deferred: u64,
    /// Due background steps dropped.
    #[serde(default)]
    pub background_dropped: u64,
    /// Ticks run.
    pub ticks: u64,
    /// Samples learned per simulated second.
    pub updates_per_s: f64,
    /// Fallbacks to the prior or to feedback only.
    pub fallbacks: u64,
    /// Training samples outside the envelope (not learned).
    #[serde(default)]
    pub outside_envelope: u64,
    /// Training samples the learner refused (not learned).
    #[serde(default)]
    pub refused: u64,
    /// Ticks blended by the learner's confidence.
    #[serde(default)]
    pub blended_ticks: u64,
    /// Mean learner weight over the blended ticks (`None`: no blending).
    #[serde(default)]
    pub mean_blend_weight: Option<f64>,
    /// Blended ticks in which the prior dominated some joint (weight < 0.5).
    #[serde(default)]
    pub prior_dominated_ticks: u64,
    /// Whether the times come from the deterministic cost model.
    pub deterministic_clock: bool,
}

impl TickReport {
    /// Builds the report from the histogram and counters; `period_s` converts counts to
    /// rates.
    pub fn new(latency: &Latency, c: &Counters, period_s: f64, deterministic_clock: bool) -> Self {
        let us = |ns: u64| ns as f64 / 1e3;
        let seconds = c.ticks as f64 * period_s;
        Self {
            p50_us: us(latency.quantile_ns(0.5)),
            p99_us: us(latency.quantile_ns(0.99)),
            max_us: us(latency.max_ns()),
            mean_us: latency.mean_ns() / 1e3,
            overruns: c.overruns,
            samples_enqueued: c.samples_enqueued,
            samples_learned: c.samples_learned,
            samples_deferred: c.samples_deferred,
            samples_dropped: c.samples_dropped,
            background_steps: c.background_steps,
            background_deferred: c.background_deferred,
            background_dropped: c.background_dropped,
            ticks: c.ticks,
            updates_per_s: if seconds > 0.0 {
                c.samples_learned as f64 / seconds
            } else {
                0.0
            },
            fallbacks: c.fallbacks,
            outside_envelope: c.outside_envelope,
            refused: c.refused,
            blended_ticks: c.blended_ticks,
            mean_blend_weight: c.mean_blend_weight(),
            prior_dominated_ticks: c.prior_dominated_ticks,
            deterministic_clock,
        }
    }
}
