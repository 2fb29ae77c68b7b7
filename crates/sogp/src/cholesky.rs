//! The one Cholesky module of the crate: the factorisation `A = L L^T` of symmetric
//! positive definite matrices (whole, step by step for a time budget, or grown by one
//! row at a time), the triangular solves with `L` and `L^T`, the inverse from `L`, and
//! the rank-one update. Every learner's factor goes through it: the exact GP's
//! `K + sn^2 I`, FITC's `K_M` and `B`, the SOGP's `K_B` when `Q` is rebuilt, and the
//! evidence workspaces.
//!
//! Column-major buffers with a leading dimension `ld`, working on the leading `n x n`
//! block (element `(i, j)` is `a[i + j * ld]`); only the lower triangle of a factor is
//! read or written. Nothing allocates.

use crate::linalg::{dot, dot4, symmetrise};

/// Cholesky factorisation in place: the lower triangle of the leading `n x n` block of
/// `a` becomes `L` with `A = L L^T`; the strict upper triangle is not touched.
///
/// Returns `false` (leaving `a` partly overwritten) if a pivot is not positive and finite.
pub fn factor(a: &mut [f64], ld: usize, n: usize) -> bool {
    (0..n).all(|j| factor_step(a, ld, n, j))
}

/// Step `j` of [`factor`] (right-looking): finishes column `j` of `L` and subtracts
/// its outer product from the trailing block, `O((n - j)^2)`. Running the steps
/// `0..n` in order is [`factor`]; a caller with a time budget can run them a few at
/// a time. Returns `false` if the pivot is not positive and finite.
pub fn factor_step(a: &mut [f64], ld: usize, n: usize, j: usize) -> bool {
    let (left, right) = a.split_at_mut((j + 1) * ld);
    let col_j = &mut left[j * ld..j * ld + n];
    let d = col_j[j];
    if !(d > 0.0 && d.is_finite()) {
        return false;
    }
    let d = d.sqrt();
    col_j[j] = d;
    let inv = 1.0 / d;
    for v in &mut col_j[j + 1..n] {
        *v *= inv;
    }
    let col_j = &left[j * ld..j * ld + n];
    for k in j + 1..n {
        let lkj = col_j[k];
        if lkj == 0.0 {
            continue;
        }
        let off = (k - j - 1) * ld;
        let col_k = &mut right[off..off + n];
        for i in k..n {
            col_k[i] -= col_j[i] * lkj;
        }
    }
    true
}

/// Solves `L x = b` in place (`b` becomes `x`) with the lower factor of [`factor`].
pub fn solve_lower(l: &[f64], ld: usize, n: usize, b: &mut [f64]) {
    solve_lower_from(l, ld, n, b, 0);
}

/// As [`solve_lower`] when `b[..start]` is known to be zero.
pub fn solve_lower_from(l: &[f64], ld: usize, n: usize, b: &mut [f64], start: usize) {
    for j in start..n {
        let col = &l[j * ld..j * ld + n];
        let xj = b[j] / col[j];
        b[j] = xj;
        if xj != 0.0 {
            for i in j + 1..n {
                b[i] -= col[i] * xj;
            }
        }
    }
}

/// Solves `L^T x = b` in place with the lower factor of [`factor`].
pub fn solve_lower_transpose(l: &[f64], ld: usize, n: usize, b: &mut [f64]) {
    for j in (0..n).rev() {
        let col = &l[j * ld..j * ld + n];
        let s = b[j] - dot(&col[j + 1..n], &b[j + 1..n]);
        b[j] = s / col[j];
    }
}

/// Grows a factor of `n` points by one (bordering): `k` holds the new column
/// `A[..n, n]` and becomes `L^{-1} k`, the new row of `L`; returns the new pivot
/// `a_nn - |L^{-1} k|^2`, whose square root is the new diagonal when it is positive
/// (the caller decides whether to accept it, then writes the row with [`append`]).
/// `O(n^2)`.
pub fn border(l: &[f64], ld: usize, n: usize, k: &mut [f64], a_nn: f64) -> f64 {
    solve_lower(l, ld, n, &mut k[..n]);
    a_nn - dot(&k[..n], &k[..n])
}

/// Writes row `n` of `L` from [`border`]: `L[n, ..n] = row`, `L[n, n] = sqrt(pivot)`
/// (returned). Touches nothing of the leading `n x n` factor.
pub fn append(l: &mut [f64], ld: usize, n: usize, row: &[f64], pivot: f64) -> f64 {
    for (j, &v) in row[..n].iter().enumerate() {
        l[n + j * ld] = v;
    }
    let d = pivot.sqrt();
    l[n + n * ld] = d;
    d
}

/// Solves `L X = B` in place for the `k <= 4` columns of `b` (column `c` is
/// `b[c * ldb..c * ldb + n]`), with `inv_diag[j] = 1 / L_jj`. For four columns the
/// arithmetic of [`solve_lower`] (multiplying by the reciprocal of the diagonal) with the
/// columns' substitution chains side by side; fewer columns are [`solve_lower`] each.
pub fn solve_lower_multi(
    l: &[f64],
    ld: usize,
    n: usize,
    inv_diag: &[f64],
    b: &mut [f64],
    ldb: usize,
    k: usize,
) {
    match k {
        0 => {}
        4 => {
            let (c0, rest) = b.split_at_mut(ldb);
            let (c1, rest) = rest.split_at_mut(ldb);
            let (c2, c3) = rest.split_at_mut(ldb);
            for j in 0..n {
                let col = &l[j * ld + j + 1..j * ld + n];
                let inv = inv_diag[j];
                let (x0, x1, x2, x3) = (c0[j] * inv, c1[j] * inv, c2[j] * inv, c3[j] * inv);
                c0[j] = x0;
                c1[j] = x1;
                c2[j] = x2;
                c3[j] = x3;
                let r = j + 1..n;
                let it = c0[r.clone()]
                    .iter_mut()
                    .zip(&mut c1[r.clone()])
                    .zip(&mut c2[r.clone()])
                    .zip(&mut c3[r]);
                for ((((a0, a1), a2), a3), &lij) in it.zip(col) {
                    *a0 -= lij * x0;
                    *a1 -= lij * x1;
                    *a2 -= lij * x2;
                    *a3 -= lij * x3;
                }
            }
        }
        // Fewer than four columns: one after the other.
        _ => {
            for c in 0..k {
                solve_lower(l, ld, n, &mut b[c * ldb..c * ldb + n]);
            }
        }
    }
}

/// Solves `L^T X = B` in place for the `k <= 4` columns of `b`, as
/// [`solve_lower_multi`] does for `L X = B`.
pub fn solve_lower_transpose_multi(
    l: &[f64],
    ld: usize,
    n: usize,
    inv_diag: &[f64],
    b: &mut [f64],
    ldb: usize,
    k: usize,
) {
    match k {
        0 => {}
        4 => {
            let (c0, rest) = b.split_at_mut(ldb);
            let (c1, rest) = rest.split_at_mut(ldb);
            let (c2, c3) = rest.split_at_mut(ldb);
            for j in (0..n).rev() {
                let col = &l[j * ld + j + 1..j * ld + n];
                let r = j + 1..n;
                let s = dot4(col, &c0[r.clone()], &c1[r.clone()], &c2[r.clone()], &c3[r]);
                let inv = inv_diag[j];
                c0[j] = (c0[j] - s[0]) * inv;
                c1[j] = (c1[j] - s[1]) * inv;
                c2[j] = (c2[j] - s[2]) * inv;
                c3[j] = (c3[j] - s[3]) * inv;
            }
        }
        // Fewer than four columns: one after the other.
        _ => {
            for c in 0..k {
                solve_lower_transpose(l, ld, n, &mut b[c * ldb..c * ldb + n]);
            }
        }
    }
}

/// `A^{-1} = L^{-T} L^{-1}` from the factor `l` into the full `n x n` block of `out`
/// (symmetric, both triangles written).
pub fn inverse(l: &[f64], ld: usize, n: usize, out: &mut [f64], ld_out: usize) {
    for k in 0..n {
        let col = &mut out[k * ld_out..k * ld_out + n];
        col.fill(0.0);
        col[k] = 1.0;
        solve_lower_from(l, ld, n, col, k);
        solve_lower_transpose(l, ld, n, col);
    }
    symmetrise(out, ld_out, n);
}

/// Updates a lower Cholesky factor in place so that `L L^T` becomes `L L^T + v v^T`
/// (`v` is destroyed). Stable (Givens-like rotations), `O(n^2)`.
pub fn rank1_update(l: &mut [f64], ld: usize, n: usize, v: &mut [f64]) {
    for k in 0..n {
        let lkk = l[k + k * ld];
        let vk = v[k];
        if vk == 0.0 {
            continue;
        }
        let r = lkk.hypot(vk);
        let c = r / lkk;
        let s = vk / lkk;
        l[k + k * ld] = r;
        let col = &mut l[k * ld..k * ld + n];
        for i in k + 1..n {
            let lik = (col[i] + s * v[i]) / c;
            v[i] = c * v[i] - s * lik;
            col[i] = lik;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::linalg::{dot, dot4, matvec, sym_rank1};

    fn spd(n: usize) -> Vec<f64> {
        let mut a = vec![0.0; n * n];
        for j in 0..n {
            for i in 0..n {
                let x = ((i * 7 + j * 3) % 5) as f64 * 0.1;
                a[i + j * n] += x;
                a[j + i * n] += x;
            }
            a[j + j * n] += n as f64;
        }
        a
    }

    #[test]
    fn cholesky_solves_and_inverts() {
        let n = 6;
        let a = spd(n);
        let mut l = a.clone();
        assert!(factor(&mut l, n, n));
        let mut inv = vec![0.0; n * n];
        inverse(&l, n, n, &mut inv, n);
        for i in 0..n {
            for j in 0..n {
                let mut s = 0.0;
                for k in 0..n {
                    s += a[i + k * n] * inv[k + j * n];
                }
                let e = if i == j { 1.0 } else { 0.0 };
                assert!((s - e).abs() < 1e-12);
            }
        }
        let b: Vec<f64> = (0..n).map(|i| i as f64 - 2.0).collect();
        let mut x = b.clone();
        solve_lower(&l, n, n, &mut x);
        solve_lower_transpose(&l, n, n, &mut x);
        let mut ax = vec![0.0; n];
        matvec(&a, n, n, &x, &mut ax);
        for i in 0..n {
            assert!((ax[i] - b[i]).abs() < 1e-12);
        }
    }

    #[test]
    fn multi_column_solves_match_the_single_ones() {
        let n = 7;
        let mut l = spd(n);
        assert!(factor(&mut l, n, n));
        let inv: Vec<f64> = (0..n).map(|j| 1.0 / l[j + j * n]).collect();
        let ldb = n + 2;
        for k in 1..=4 {
            let b: Vec<f64> = (0..k * ldb).map(|i| (i as f64 * 0.37).sin()).collect();
            let (mut fwd, mut bwd) = (b.clone(), b.clone());
            solve_lower_multi(&l, n, n, &inv, &mut fwd, ldb, k);
            solve_lower_transpose_multi(&l, n, n, &inv, &mut bwd, ldb, k);
            for c in 0..k {
                let (mut f1, mut b1) = (
                    b[c * ldb..c * ldb + n].to_vec(),
                    b[c * ldb..c * ldb + n].to_vec(),
                );
                solve_lower(&l, n, n, &mut f1);
                solve_lower_transpose(&l, n, n, &mut b1);
                for i in 0..n {
                    assert!((fwd[c * ldb + i] - f1[i]).abs() < 1e-13, "k {k} col {c}");
                    assert!((bwd[c * ldb + i] - b1[i]).abs() < 1e-13, "k {k} col {c}");
                }
                // Entries beyond n are not touched.
                assert_eq!(
                    &fwd[c * ldb + n..(c + 1) * ldb],
                    &b[c * ldb + n..(c + 1) * ldb]
                );
            }
        }
        let a: Vec<f64> = (0..9).map(|i| i as f64 - 3.5).collect();
        let bs: Vec<Vec<f64>> = (0..4)
            .map(|c| (0..9).map(|i| ((i + c) as f64).cos()).collect())
            .collect();
        let d4 = dot4(&a, &bs[0], &bs[1], &bs[2], &bs[3]);
        for c in 0..4 {
            assert_eq!(d4[c], dot(&a, &bs[c]));
        }
    }

    #[test]
    fn rank1_update_matches_refactorisation() {
        let n = 5;
        let mut a = spd(n);
        let mut l = a.clone();
        assert!(factor(&mut l, n, n));
        let v: Vec<f64> = (0..n).map(|i| 0.3 * i as f64 - 0.5).collect();
        let mut w = v.clone();
        rank1_update(&mut l, n, n, &mut w);
        sym_rank1(&mut a, n, n, 1.0, &v);
        let mut l2 = a.clone();
        assert!(factor(&mut l2, n, n));
        for j in 0..n {
            for i in j..n {
                assert!((l[i + j * n] - l2[i + j * n]).abs() < 1e-12);
            }
        }
    }

    #[test]
    fn not_positive_definite_is_reported() {
        let mut a = vec![1.0, 2.0, 2.0, 1.0];
        assert!(!factor(&mut a, 2, 2));
    }

    #[test]
    fn bordering_grows_the_factor_of_the_whole_matrix() {
        let n = 6;
        let a = spd(n);
        let mut whole = a.clone();
        assert!(factor(&mut whole, n, n));
        let mut grown = vec![0.0; n * n];
        for m in 0..n {
            let mut k: Vec<f64> = (0..m).map(|i| a[i + m * n]).collect();
            let pivot = border(&grown, n, m, &mut k, a[m + m * n]);
            assert!(pivot > 0.0);
            let d = append(&mut grown, n, m, &k, pivot);
            assert_eq!(d, grown[m + m * n]);
        }
        for j in 0..n {
            for i in j..n {
                assert!(
                    (grown[i + j * n] - whole[i + j * n]).abs() < 1e-12,
                    "({i}, {j})"
                );
            }
        }
    }
}
