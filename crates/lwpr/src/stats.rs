//! Counters of what the model did: receptive fields created, pruned, refused or replaced
//! at full capacity (and whether the capacity was reached), projections added, learning
//! rates reduced by the step guard.

use serde::{Deserialize, Serialize};

/// Structural statistics of one output dimension.
///
/// Invariant: `rfs == created - replaced - pruned` (a replacement creates an RF without
/// growing the pool).
#[derive(Clone, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(default)]
pub struct OutputStats {
    /// Receptive fields currently alive.
    pub rfs: usize,
    /// Receptive fields created (by training points and by queries, with or without a
    /// prior, including replacements).
    pub created: u64,
    /// Of `created`: initialised from the prior (thesis Algorithm 4).
    pub created_from_prior: u64,
    /// Of `created`: created by [`Lwpr::query`](crate::Lwpr::query) rather than by a
    /// training point.
    pub created_at_query: u64,
    /// Receptive fields pruned (two RFs activated above `w_prune`).
    pub pruned: u64,
    /// New receptive fields not created because the pool was full
    /// ([`PoolFullPolicy::Skip`](crate::PoolFullPolicy::Skip)).
    pub refused: u64,
    /// Receptive fields overwritten because the pool was full
    /// ([`PoolFullPolicy::ReplaceWeakest`](crate::PoolFullPolicy::ReplaceWeakest)).
    pub replaced: u64,
    /// PLS projections added.
    pub projections_added: u64,
    /// Updates at which a projection was due but the RF already had `max_projections`.
    pub projections_refused: u64,
    /// Learning rates halved by the step guard of the metric update.
    pub rate_reductions: u64,
    /// RF creations at which the prior returned non-finite values: a training point
    /// then gets a plain RF, a query none.
    pub prior_failures: u64,
    /// Whether the pool has reached its capacity `max_rfs` at some point: it was full
    /// after a creation, or a new RF was due while it was full (then `refused` or
    /// `replaced` counts the samples that found it full). Once true it stays true,
    /// also after pruning. A model that keeps finding its pool full learns new regions
    /// poorly or not at all: raise `max_rfs` (see
    /// [`LwprConfig::max_rfs`](crate::LwprConfig::max_rfs) for the memory per RF).
    pub capacity_reached: bool,
}

/// Statistics of a whole model, from [`Lwpr::stats`](crate::Lwpr::stats).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct LwprStats {
    /// Training samples seen (learned; refused samples are not counted).
    pub n_data: u64,
    /// Training samples refused by the outlier gate (`outlier_gate`), not learned.
    #[serde(default)]
    pub outliers: u64,
    /// Receptive-field capacity per output.
    pub max_rfs: usize,
    /// Whether any output's pool has reached `max_rfs`
    /// ([`OutputStats::capacity_reached`]).
    #[serde(default)]
    pub capacity_reached: bool,
    /// New receptive fields that were due while the pool was full, summed over the
    /// outputs (`refused + replaced`): samples that found no free slot.
    #[serde(default)]
    pub capacity_misses: u64,
    /// Projection capacity per receptive field.
    pub max_projections: usize,
    /// Per output dimension.
    pub outputs: Vec<OutputStats>,
    /// Mean number of PLS projections of the RFs of each output (0 without RFs).
    pub mean_projections: Vec<f64>,
}

impl LwprStats {
    /// Receptive fields of every output, summed.
    pub fn total_rfs(&self) -> usize {
        self.outputs.iter().map(|o| o.rfs).sum()
    }

    /// Receptive fields per output.
    pub fn rfs_per_output(&self) -> Vec<usize> {
        self.outputs.iter().map(|o| o.rfs).collect()
    }

    /// The outputs whose pool has reached `max_rfs`.
    pub fn outputs_at_capacity(&self) -> Vec<usize> {
        (0..self.outputs.len())
            .filter(|&d| self.outputs[d].capacity_reached)
            .collect()
    }
}
