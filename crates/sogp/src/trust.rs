//! The box online hyperparameter learning explores: `|theta| <= MAX_LOG` for every
//! log-hyperparameter, and with a trust region (`GpConfig::hyper_trust = r`) within
//! `r` of the anchor, the values online learning started from (`docs/algorithms.md`,
//! "Trust region"). Objectives are evaluated at the point clamped onto the box and
//! are flat outside it: the gradient of a clamped coordinate is zero.

use crate::config::MAX_HYPER_TRUST;
use crate::error::{Result, invalid_model};

/// Largest magnitude of a log-hyperparameter explored.
pub(crate) const MAX_LOG: f64 = 15.0;

/// The bounds of a coordinate whose anchor is `a` (`None`: no anchor, or no trust
/// region): `[-MAX_LOG, MAX_LOG]`, intersected with `[a - r, a + r]`. An anchor beyond
/// the outer box by more than `r` gets the box's nearest edge.
fn bounds(a: Option<f64>, trust: Option<f64>) -> (f64, f64) {
    let (Some(a), Some(r)) = (a, trust) else {
        return (-MAX_LOG, MAX_LOG);
    };
    let (lo, hi) = ((a - r).max(-MAX_LOG), (a + r).min(MAX_LOG));
    if lo <= hi {
        (lo, hi)
    } else {
        let e = a.clamp(-MAX_LOG, MAX_LOG);
        (e, e)
    }
}

/// Clamps the finite point `p` onto the box about `anchor` (`trust`: the region's
/// half-width, `None` for `|theta| <= MAX_LOG` only), writing the result into `point`
/// and which coordinates moved into `clamped`. All slices have `p`'s length, except
/// `anchor`, which may be empty when `trust` is `None`.
pub(crate) fn clamp_into(
    p: &[f64],
    anchor: &[f64],
    trust: Option<f64>,
    point: &mut [f64],
    clamped: &mut [bool],
) {
    for (i, ((x, &v), c)) in point.iter_mut().zip(p).zip(clamped).enumerate() {
        let (lo, hi) = bounds(anchor.get(i).copied(), trust);
        *x = v.clamp(lo, hi);
        *c = *x != v;
    }
}

/// Zeroes the gradient of the clamped coordinates (the objective is flat there).
pub(crate) fn flatten(grad: &mut [f64], clamped: &[bool]) {
    for (g, &c) in grad.iter_mut().zip(clamped) {
        if c {
            *g = 0.0;
        }
    }
}

/// Checks a loaded learner's trust region: `trust` in `0 < r <= MAX_HYPER_TRUST` (or
/// none) and an anchor of `n` finite values (or none). `path` names the learner.
pub(crate) fn check_loaded(path: &str, trust: Option<f64>, anchor: &[f64], n: usize) -> Result<()> {
    if let Some(r) = trust
        && !(r > 0.0 && r <= MAX_HYPER_TRUST)
    {
        return Err(invalid_model(
            format!("{path}.trust"),
            format!("{r} is not in 0 < trust <= MAX_HYPER_TRUST"),
        ));
    }
    if !(anchor.is_empty() || anchor.len() == n) {
        return Err(invalid_model(
            format!("{path}.anchor"),
            format!("has {} values, expected {n} (or none)", anchor.len()),
        ));
    }
    if let Some(i) = anchor.iter().position(|v| !v.is_finite()) {
        return Err(invalid_model(
            format!("{path}.anchor[{i}]"),
            "is not finite",
        ));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_box_is_the_trust_region_inside_the_outer_bound() {
        let (mut x, mut c) = ([0.0; 4], [false; 4]);
        let anchor = [0.0, 14.5, -20.0, 1.0];
        clamp_into(&[3.0, 16.0, 0.0, 1.5], &anchor, Some(1.0), &mut x, &mut c);
        assert_eq!(x, [1.0, 15.0, -15.0, 1.5]);
        assert_eq!(c, [true, true, true, false]);
        clamp_into(&[3.0, 16.0, -16.0, 1.5], &[], None, &mut x, &mut c);
        assert_eq!(x, [3.0, 15.0, -15.0, 1.5]);
        assert_eq!(c, [false, true, true, false]);
        let mut g = [1.0, 2.0, 3.0, 4.0];
        flatten(&mut g, &c);
        assert_eq!(g, [1.0, 0.0, 0.0, 4.0]);
    }
}
