//! The rollback journal that makes `update` and `query` transactional.
//!
//! Before a receptive field is first written during a transaction, the parts of its slot
//! that the change can reach are appended to a preallocated arena (sized at
//! construction for every slot, so nothing is ever allocated): for training, everything
//! that training writes, with the live projections (and a projection about to be
//! added, when it is);
//! for creation, replacement and pruning, which overwrite the whole slot, all of it.
//! The arena is packed in the order of saving, so a transaction that touches a few RFs
//! uses (and keeps in cache) only its first few kilobytes. If anything went non-finite
//! the copies are written back, with the pool's length and the output's counters, and
//! the derived caches are recomputed from the restored state (they are a function of
//! it, as loading relies on): the model is exactly as before.

use crate::pool::Pool;
use crate::stats::OutputStats;

/// Which parts of a slot an arena entry holds.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
struct Plan {
    /// `mean_x`, `var_x`, `D`, `M`, `alpha`, `beta0`, `SSp`, `sum_e2`.
    base: bool,
    /// The centre `c` (training never changes it).
    centre: bool,
    /// The meta-learning state `b`, `h` (training changes it only with `meta`).
    meta: bool,
    /// Projections `from..to` of the per-projection arrays.
    from: usize,
    to: usize,
}

/// Applies `$body` to each part of slot `$k` of `$pool` that `$plan` names, in a fixed
/// order, binding the part's slice (shared or `mut`) to `$s`.
macro_rules! for_parts {
    ($pool:expr, $k:expr, $plan:expr, [$($m:tt)?], |$s:ident| $body:block) => {{
        let pool = $pool;
        let (k, plan) = ($k, $plan);
        let (n, ml, rc) = (pool.n, pool.ml, pool.rc);
        let vr = k * n..(k + 1) * n;
        let mr = k * ml..(k + 1) * ml;
        let pv = (k * rc + plan.from) * n..(k * rc + plan.to) * n;
        let ps = k * rc + plan.from..k * rc + plan.to;
        if plan.centre {
            let $s = &$($m)? pool.c[vr.clone()];
            $body
        }
        if plan.base {
            { let $s = &$($m)? pool.mean_x[vr.clone()]; $body }
            { let $s = &$($m)? pool.var_x[vr.clone()]; $body }
            { let $s = &$($m)? pool.d[mr.clone()]; $body }
            { let $s = &$($m)? pool.m[mr.clone()]; $body }
            { let $s = &$($m)? pool.alpha[mr.clone()]; $body }
        }
        if plan.meta {
            { let $s = &$($m)? pool.meta_b[mr.clone()]; $body }
            { let $s = &$($m)? pool.meta_h[mr.clone()]; $body }
        }
        { let $s = &$($m)? pool.u[pv.clone()]; $body }
        { let $s = &$($m)? pool.p[pv.clone()]; $body }
        { let $s = &$($m)? pool.sxy[pv.clone()]; $body }
        { let $s = &$($m)? pool.ssx[pv.clone()]; $body }
        { let $s = &$($m)? pool.beta[ps.clone()]; $body }
        { let $s = &$($m)? pool.ss_s2[ps.clone()]; $body }
        { let $s = &$($m)? pool.ss_y[ps.clone()]; $body }
        { let $s = &$($m)? pool.sum_w[ps.clone()]; $body }
        { let $s = &$($m)? pool.n_data[ps.clone()]; $body }
        { let $s = &$($m)? pool.lambda[ps.clone()]; $body }
        { let $s = &$($m)? pool.sum_e_cv2[ps.clone()]; $body }
        { let $s = &$($m)? pool.h_tr[ps.clone()]; $body }
        { let $s = &$($m)? pool.r_tr[ps.clone()]; $body }
        if plan.base {
            { let $s = &$($m)? pool.beta0[k..k + 1]; $body }
            { let $s = &$($m)? pool.ssp[k..k + 1]; $body }
            { let $s = &$($m)? pool.sum_e2[k..k + 1]; $body }
        }
    }};
}

/// One saved part of a slot.
#[derive(Clone, Copy, Debug)]
struct Entry {
    slot: usize,
    plan: Plan,
    offset: usize,
}

/// How much of a slot is saved.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Saved {
    /// Nothing.
    No,
    /// What training writes: projections `..proj`, with `b`, `h` if `meta`.
    Training { proj: usize, meta: bool },
    /// Everything.
    Full,
}

/// Rollback storage of one output's pool.
#[derive(Debug)]
pub(crate) struct Journal {
    /// Saved parts, packed in the order of saving.
    arena: Vec<f64>,
    used: usize,
    entries: Vec<Entry>,
    /// Per slot: what is saved.
    saved: Vec<Saved>,
    /// The saved slots (at most one entry per slot), with their projection count and
    /// trust flag before the transaction.
    touched: Vec<(usize, usize, bool)>,
    /// Pool length and counters at the start of the transaction.
    len: usize,
    stats: OutputStats,
}

impl Clone for Journal {
    /// A journal of the same capacity (a derived `clone` would shrink the lists to their
    /// length, and the copy would allocate at its first transaction). Between
    /// transactions the arena holds nothing of value, so the copy gets a fresh one.
    fn clone(&self) -> Journal {
        debug_assert!(self.touched.is_empty() && self.entries.is_empty());
        Journal {
            arena: vec![0.0; self.arena.len()],
            used: 0,
            entries: Vec::with_capacity(self.entries.capacity()),
            saved: vec![Saved::No; self.saved.len()],
            touched: Vec::with_capacity(self.touched.capacity()),
            len: 0,
            stats: OutputStats::default(),
        }
    }
}

impl Journal {
    /// Storage for a pool of `cap` slots with `n` inputs, metric length `ml` and `rc`
    /// projections: room for every stored number of every slot (the zeroed arena is
    /// mapped lazily by the system, so the part a transaction never reaches costs no
    /// physical memory).
    pub fn new(n: usize, ml: usize, rc: usize, cap: usize) -> Journal {
        let per_rf = 3 * n + 5 * ml + 4 * rc * n + 9 * rc + 3;
        Journal {
            arena: vec![0.0; per_rf * cap],
            used: 0,
            entries: Vec::with_capacity(2 * cap),
            saved: vec![Saved::No; cap],
            touched: Vec::with_capacity(cap),
            len: 0,
            stats: OutputStats::default(),
        }
    }

    /// Starts a transaction on `pool`.
    #[inline]
    pub fn begin(&mut self, pool: &Pool, stats: &OutputStats) {
        debug_assert!(self.touched.is_empty() && self.entries.is_empty());
        self.len = pool.len;
        self.stats.clone_from(stats);
    }

    fn push(&mut self, pool: &Pool, k: usize, plan: Plan) {
        let offset = self.used;
        let arena = &mut self.arena;
        let mut at = offset;
        for_parts!(pool, k, plan, [], |s| {
            arena[at..at + s.len()].copy_from_slice(s);
            at += s.len();
        });
        self.used = at;
        self.entries.push(Entry {
            slot: k,
            plan,
            offset,
        });
    }

    fn first_save(&mut self, pool: &Pool, k: usize) {
        self.touched.push((k, pool.n_reg[k], pool.trusted[k]));
    }

    /// Saves what training RF `k` can change (with its live projections; see
    /// [`save_projection`](Self::save_projection) for one being added) before it is
    /// trained. Kept out of line, so that the training loop stays small.
    #[inline(never)]
    pub fn save_training(&mut self, pool: &Pool, k: usize, meta: bool) {
        if self.saved[k] != Saved::No {
            return;
        }
        let proj = pool.n_reg[k];
        self.first_save(pool, k);
        let plan = Plan {
            base: true,
            centre: false,
            meta,
            from: 0,
            to: proj,
        };
        self.push(pool, k, plan);
        self.saved[k] = Saved::Training { proj, meta };
    }

    /// Saves projection `j` of RF `k` (saved for training) before it is initialised as
    /// an added projection.
    pub fn save_projection(&mut self, pool: &Pool, k: usize, j: usize) {
        if let Saved::Training { proj, meta } = self.saved[k]
            && proj <= j
        {
            let plan = Plan {
                base: false,
                centre: false,
                meta: false,
                from: proj,
                to: j + 1,
            };
            self.push(pool, k, plan);
            self.saved[k] = Saved::Training { proj: j + 1, meta };
        }
    }

    /// Saves all of slot `k` before it is overwritten (creation, replacement, pruning).
    pub fn save_full(&mut self, pool: &Pool, k: usize) {
        let plan = match self.saved[k] {
            Saved::Full => return,
            Saved::No => {
                self.first_save(pool, k);
                Plan {
                    base: true,
                    centre: true,
                    meta: true,
                    from: 0,
                    to: pool.rc,
                }
            }
            // the parts training did not save are still untouched
            Saved::Training { proj, meta } => Plan {
                base: false,
                centre: true,
                meta: !meta,
                from: proj,
                to: pool.rc,
            },
        };
        self.push(pool, k, plan);
        self.saved[k] = Saved::Full;
    }

    /// Ends the transaction keeping the changes.
    #[inline]
    pub fn commit(&mut self) {
        for &(k, _, _) in &self.touched {
            self.saved[k] = Saved::No;
        }
        self.touched.clear();
        self.entries.clear();
        self.used = 0;
    }

    /// Ends the transaction undoing every change to `pool` and `stats` since
    /// [`begin`](Self::begin).
    pub fn rollback(&mut self, pool: &mut Pool, stats: &mut OutputStats) {
        for e in &self.entries {
            let mut at = e.offset;
            let arena = &self.arena;
            for_parts!(&mut *pool, e.slot, e.plan, [mut], |s| {
                s.copy_from_slice(&arena[at..at + s.len()]);
                at += s.len();
            });
            debug_assert!(at <= self.used);
        }
        pool.len = self.len;
        for &(k, n_reg, trusted) in &self.touched {
            pool.n_reg[k] = n_reg;
            pool.trusted[k] = trusted;
            if k < pool.len {
                pool.refresh_derived(k);
            }
        }
        stats.clone_from(&self.stats);
        self.commit();
    }
}

#[cfg(test)]
mod tests {
    use crate::config::{LwprConfig, MatrixSpec, PoolFullPolicy};
    use crate::error::LwprError;
    use crate::model::Lwpr;
    use crate::pool::Pool;

    /// A deterministic generator (SplitMix64) of samples on `[-1.2, 1.2]^2`.
    struct Gen(u64);

    impl Gen {
        fn next(&mut self) -> f64 {
            self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
            let mut z = self.0;
            z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
            z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
            z ^= z >> 31;
            (z >> 11) as f64 / (1u64 << 53) as f64 * 2.4 - 1.2
        }
    }

    /// Every stored number of every slot (live or not, projections beyond the live ones
    /// included), and the derived caches of the live projections of the live slots.
    fn same_pool(a: &Pool, b: &Pool) -> bool {
        if (a.len, &a.n_reg, &a.trusted) != (b.len, &b.n_reg, &b.trusted) {
            return false;
        }
        a.fields().iter().zip(b.fields()).all(|(fa, fb)| {
            if fa.kind.is_derived() {
                (0..a.len).all(|k| {
                    let e = a.extent(fa.kind, fa.stride, k, 0, a.n_reg[k]);
                    fa.data[e.clone()] == fb.data[e]
                })
            } else {
                fa.data == fb.data
            }
        })
    }

    /// After a refused update every pool is as before, down to the stale data.
    #[test]
    fn a_rollback_restores_the_full_state() {
        let tuned = LwprConfig {
            init_d: MatrixSpec::Scalar(50.0),
            init_alpha: MatrixSpec::Scalar(250.0),
            w_gen: 0.2,
            ..LwprConfig::default()
        };
        let configs = [
            LwprConfig {
                w_prune: 0.3,
                ..tuned.clone()
            },
            LwprConfig {
                max_rfs: 6,
                pool_full: PoolFullPolicy::ReplaceWeakest,
                ..tuned.clone()
            },
            LwprConfig {
                max_rfs: 6,
                ..tuned.clone()
            },
            LwprConfig {
                meta: true,
                diag_only: false,
                init_d: MatrixSpec::Scalar(1.0),
                ..tuned.clone()
            },
            LwprConfig {
                init_d: MatrixSpec::Scalar(1.0),
                ..tuned.clone()
            },
        ];
        for (ci, config) in configs.into_iter().enumerate() {
            let mut m = Lwpr::new(config, 3, 2).unwrap();
            let mut g = Gen(ci as u64);
            for _ in 0..800 {
                let x = [g.next(), g.next(), g.next()];
                m.update(&x, &[(3.0 * x[0]).sin() * x[1] + x[2], 0.0])
                    .unwrap();
            }
            // output 1: every RF's next update overflows
            let p = &mut m.pools[1];
            for k in 0..p.len {
                p.var_x[k * p.n] = 1e308;
            }
            let (mut refused, mut accepted) = (0, 0);
            for _ in 0..400 {
                let before = m.clone();
                let x = [g.next(), g.next(), g.next()];
                match m.update(&x, &[(3.0 * x[0]).sin() * x[1] + x[2], 0.0]) {
                    Err(LwprError::NonFiniteUpdate { output: 1, .. }) => {
                        refused += 1;
                        assert!(
                            m.pools
                                .iter()
                                .zip(&before.pools)
                                .all(|(a, b)| same_pool(a, b)),
                            "config {ci}: a pool changed"
                        );
                        assert_eq!(m.stats, before.stats);
                        assert_eq!(
                            (&m.mean_x, &m.var_x, m.n_data),
                            (&before.mean_x, &before.var_x, before.n_data)
                        );
                        for j in &m.journals {
                            assert!(j.touched.is_empty() && j.entries.is_empty());
                            assert!(j.saved.iter().all(|&s| s == super::Saved::No));
                        }
                    }
                    Ok(_) => accepted += 1,
                    Err(e) => panic!("config {ci}: {e}"),
                }
            }
            assert!(
                refused > 20,
                "config {ci}: {refused} refused, {accepted} accepted"
            );
        }
    }
}
