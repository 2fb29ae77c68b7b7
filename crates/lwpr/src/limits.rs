//! Documented limits on everything a user sizes or feeds in.
//!
//! Sizes ([`MAX_INPUTS`], [`MAX_OUTPUTS`], [`MAX_RFS`] and the memory budget
//! [`MAX_MODEL_BYTES`]) are checked with checked arithmetic by [`Lwpr::new`] and by
//! every load before anything is allocated, so that no configuration or file can make
//! the process abort on an allocation. Values ([`MAX_MAGNITUDE`], [`MIN_NORM`],
//! [`MAX_NORM`]) bound what one update can produce, so that a finite sample never makes
//! a model quantity overflow; see [`Lwpr::update`] for the transactional rule that
//! backs them up.
//!
//! [`Lwpr::new`]: crate::Lwpr::new
//! [`Lwpr::update`]: crate::Lwpr::update

/// Largest number of inputs `n_in`. Far beyond any arm (a 7-DOF arm's `[q, qd, qdd]`
/// is 21-D); it keeps `n_in^2` (the full metric) and `max_projections x n_in` small
/// numbers, so that the memory budget below is the check that matters.
pub const MAX_INPUTS: usize = 1024;

/// Largest number of outputs `n_out` (one receptive-field pool each).
pub const MAX_OUTPUTS: usize = 1024;

/// Largest `max_rfs` (receptive fields per output). Every update and prediction visits
/// every receptive field of every output, at a few nanoseconds per input each, so a
/// larger pool would no longer fit a control loop; it also bounds the memory together
/// with [`MAX_MODEL_BYTES`].
pub const MAX_RFS: usize = 100_000;

/// Memory budget of one model in bytes (2 GiB): the receptive-field pools of all
/// outputs (`max_rfs` slots of every per-RF array), the rollback arena that makes
/// [`update`](crate::Lwpr::update) transactional (room for every stored number of
/// every slot), and the scratch buffers. A configuration that needs more (for example
/// `max_rfs = 100000` on 18 inputs and 6 outputs, about 9.5 GiB) is refused with an error giving the amount, instead of an
/// allocation failure that would abort the process.
pub const MAX_MODEL_BYTES: u64 = 2 << 30;

/// Largest magnitude of an input or output, in original units and after normalisation
/// (`|x_i|`, `|x_i / norm_in_i|`, `|y_i|`, `|y_i / norm_out_i|`), that
/// [`update`](crate::Lwpr::update) and [`query`](crate::Lwpr::query) accept.
///
/// Why 1e60: the highest-degree terms one update forms are products of four data
/// magnitudes (for example the gradient trace `r <- lambda r + w^2 e_cv^2 s^2 / (1 - h)`,
/// with `|1 / (1 - h)| <= 1e10` by its guard, and squared sums over up to
/// [`MAX_INPUTS`] entries), at most about `1e10 * 1e3 * (2e60)^4 ~ 1e255`, which
/// leaves a margin of 50 orders of magnitude below `f64::MAX ~ 1.8e308` for the
/// forgetting-weighted accumulation of such terms. Anything a model of physical data
/// sees is many orders of magnitude smaller.
pub const MAX_MAGNITUDE: f64 = 1e60;

/// Smallest normalisation factor (`norm_in`, `norm_out`). Dividing by it multiplies by at
/// most 1e100, a finite number (`norm_out = 1e-320`, a subnormal, would make the
/// reciprocal infinite). Chosen far below any physical scale, so that `"std"`
/// normalisation of a nearly constant column keeps its value (it is below this only for
/// an exactly constant column, where [`resolve_std`](crate::LwprConfig::resolve_std)
/// uses 1).
pub const MIN_NORM: f64 = 1e-100;

/// Largest normalisation factor (`norm_in`, `norm_out`), the mirror image of
/// [`MIN_NORM`].
pub const MAX_NORM: f64 = 1e100;

/// Bytes of one model with `n` inputs, `n_out` outputs, metric length `ml`, `rc`
/// projections per RF and `cap` RFs per output: the pools, their rollback copies, the
/// per-slot journal marks and the scratch buffers. `None` on overflow.
pub(crate) fn model_bytes(n: usize, n_out: usize, ml: usize, rc: usize, cap: usize) -> Option<u64> {
    let (n, n_out, ml, rc, cap) = (n as u64, n_out as u64, ml as u64, rc as u64, cap as u64);
    // per RF: c, mean_x, var_x, slope (n each); D, M, alpha, b, h (ml each);
    // U, P, SXY, SSX, A (rc x n each); 9 scalars per projection; 3 scalars
    let floats = n
        .checked_mul(4)?
        .checked_add(ml.checked_mul(5)?)?
        .checked_add(rc.checked_mul(n)?.checked_mul(5)?)?
        .checked_add(rc.checked_mul(9)?)?
        .checked_add(3)?;
    // the stored numbers (all but the derived slope and A), saved by the journal
    let stored = floats.checked_sub(n)?.checked_sub(rc.checked_mul(n)?)?;
    // the pool's floats, the number of projections (8 bytes) and the trust flag (1
    // byte); the journal's copy of the stored numbers, its per-slot mark (16 bytes),
    // list entry (24) and two arena entries (2 x 64)
    let per_rf = floats
        .checked_mul(8)?
        .checked_add(9)?
        .checked_add(stored.checked_mul(8)?)?
        .checked_add(168)?;
    let pools = per_rf.checked_mul(cap)?.checked_mul(n_out)?;
    // workspace and expanded parameters (a generous count of their vectors)
    let scratch = rc
        .checked_mul(n)?
        .checked_add(n_out.checked_mul(n)?)?
        .checked_add(ml.checked_mul(8)?)?
        .checked_add(n.checked_mul(16)?)?
        .checked_add(n_out.checked_mul(8)?)?
        .checked_add(rc.checked_mul(8)?)?
        .checked_mul(8)?;
    pools.checked_add(scratch)
}

/// `bytes` as a short human-readable amount.
pub(crate) fn human_bytes(bytes: u64) -> String {
    const UNITS: [&str; 5] = ["B", "KiB", "MiB", "GiB", "TiB"];
    let mut v = bytes as f64;
    let mut u = 0;
    while v >= 1024.0 && u + 1 < UNITS.len() {
        v /= 1024.0;
        u += 1;
    }
    if u == 0 {
        format!("{bytes} B")
    } else {
        format!("{v:.1} {}", UNITS[u])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The per-RF formula documented at `LwprConfig::max_rfs`.
    fn doc_bytes_per_rf(n: u64, m: u64, p: u64) -> u64 {
        56 * n + 80 * m + 72 * p * n + 144 * p + 225
    }

    #[test]
    fn documented_bytes_per_rf() {
        for (n, full, p) in [
            (18, false, 10),
            (21, false, 10),
            (21, false, 21),
            (7, true, 7),
            (1, false, 1),
        ] {
            let m = if full { n * n } else { n };
            let one = model_bytes(n, 1, m, p, 1).unwrap();
            let two = model_bytes(n, 1, m, p, 2).unwrap();
            let per_rf = two - one;
            assert_eq!(
                per_rf,
                doc_bytes_per_rf(n as u64, m as u64, p as u64),
                "n {n} m {m} p {p}"
            );
        }
        assert_eq!(doc_bytes_per_rf(18, 18, 10), 17_073);
        assert_eq!(doc_bytes_per_rf(21, 21, 10), 19_641);
        assert_eq!(doc_bytes_per_rf(21, 21, 21), 37_857);
        // the default capacity on 21 inputs and 7 outputs: 262 MiB, within the budget
        let b = model_bytes(21, 7, 21, 10, 2000).unwrap();
        assert_eq!(human_bytes(b), "262.2 MiB");
        assert!(b < MAX_MODEL_BYTES);
    }

    #[test]
    fn budget_arithmetic() {
        // the default 18-D, 6-output model (2000 RFs per output): ~9.2 kB per RF and
        // output, ~7.7 kB of rollback
        let b = model_bytes(18, 6, 18, 10, 2000).unwrap();
        assert!((200_000_000..210_000_000).contains(&b), "{b}");
        assert!(b < MAX_MODEL_BYTES);
        // the capacity = 100000 on 18 inputs: refused by the budget
        assert!(model_bytes(18, 6, 18, 10, 100_000).unwrap() > MAX_MODEL_BYTES);
        assert_eq!(model_bytes(usize::MAX, 1, 1, 1, 1), None);
        assert_eq!(model_bytes(1, 1, 1, 1, usize::MAX), None);
        assert_eq!(human_bytes(512), "512 B");
        assert_eq!(human_bytes(3 << 30), "3.0 GiB");
    }
}
