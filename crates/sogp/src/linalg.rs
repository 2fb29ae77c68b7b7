//! Small dense linear-algebra kernels on column-major buffers with a leading dimension.
//!
//! The models keep their matrices in preallocated `Vec<f64>` buffers of a fixed capacity
//! and work on the leading `n x n` block; element `(i, j)` of a buffer with leading
//! dimension `ld` is `a[i + j * ld]`. None of these functions allocates, which is what
//! lets `update`, `predict` and the hyperparameter steps run allocation-free.

/// Cholesky factorisation in place: the lower triangle of the leading `n x n` block of
/// `a` becomes `L` with `A = L L^T`; the strict upper triangle is not touched.
///
/// Returns `false` (leaving `a` partly overwritten) if a pivot is not positive and finite.
pub fn cholesky(a: &mut [f64], ld: usize, n: usize) -> bool {
    (0..n).all(|j| cholesky_step(a, ld, n, j))
}

/// Step `j` of [`cholesky`] (right-looking): finishes column `j` of `L` and subtracts
/// its outer product from the trailing block, `O((n - j)^2)`. Running the steps
/// `0..n` in order is [`cholesky`]; a caller with a time budget can run them a few at
/// a time. Returns `false` if the pivot is not positive and finite.
pub fn cholesky_step(a: &mut [f64], ld: usize, n: usize, j: usize) -> bool {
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

/// Solves `L x = b` in place (`b` becomes `x`) with the lower factor of [`cholesky`].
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

/// Solves `L^T x = b` in place with the lower factor of [`cholesky`].
pub fn solve_lower_transpose(l: &[f64], ld: usize, n: usize, b: &mut [f64]) {
    for j in (0..n).rev() {
        let col = &l[j * ld..j * ld + n];
        let s = b[j] - dot(&col[j + 1..n], &b[j + 1..n]);
        b[j] = s / col[j];
    }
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

/// `[a . b0, a . b1, a . b2, a . b3]` in one pass over `a`, each with the partial sums
/// of [`dot`] (so `dot4(a, b, ..)[0] == dot(a, b)`).
#[inline]
pub fn dot4(a: &[f64], b0: &[f64], b1: &[f64], b2: &[f64], b3: &[f64]) -> [f64; 4] {
    let n = a.len();
    let (b0, b1, b2, b3) = (&b0[..n], &b1[..n], &b2[..n], &b3[..n]);
    let mut acc = [[0.0f64; 4]; 4];
    let full = n - n % 4;
    for i in (0..full).step_by(4) {
        let x = &a[i..i + 4];
        for (accc, bc) in acc.iter_mut().zip([b0, b1, b2, b3]) {
            let y = &bc[i..i + 4];
            for k in 0..4 {
                accc[k] += x[k] * y[k];
            }
        }
    }
    let mut out = [0.0; 4];
    for (c, bc) in [b0, b1, b2, b3].into_iter().enumerate() {
        let a4 = &acc[c];
        let mut s = (a4[0] + a4[2]) + (a4[1] + a4[3]);
        for i in full..n {
            s += a[i] * bc[i];
        }
        out[c] = s;
    }
    out
}

/// `A^{-1} = L^{-T} L^{-1}` from the factor `l` into the full `n x n` block of `out`
/// (symmetric, both triangles written).
pub fn inverse_from_cholesky(l: &[f64], ld: usize, n: usize, out: &mut [f64], ld_out: usize) {
    for k in 0..n {
        let col = &mut out[k * ld_out..k * ld_out + n];
        col.fill(0.0);
        col[k] = 1.0;
        solve_lower_from(l, ld, n, col, k);
        solve_lower_transpose(l, ld, n, col);
    }
    symmetrise(out, ld_out, n);
}

/// `y = A x` for the full (both triangles stored) `n x n` block of `a`.
pub fn matvec(a: &[f64], ld: usize, n: usize, x: &[f64], y: &mut [f64]) {
    y[..n].fill(0.0);
    for (j, &xj) in x[..n].iter().enumerate() {
        if xj == 0.0 {
            continue;
        }
        let col = &a[j * ld..j * ld + n];
        for (yi, &aij) in y[..n].iter_mut().zip(col) {
            *yi += aij * xj;
        }
    }
}

/// `x^T A x` for the full `n x n` block of `a`.
pub fn quadratic_form(a: &[f64], ld: usize, n: usize, x: &[f64]) -> f64 {
    let mut total = 0.0;
    for (j, &xj) in x[..n].iter().enumerate() {
        let col = &a[j * ld..j * ld + n];
        total += xj * dot(col, &x[..n]);
    }
    total
}

/// Dot product of two equally long slices (the shorter length if they differ).
///
/// Four independent partial sums, so that the compiler can keep them in vector
/// registers (a single running sum is a serial chain of additions that it may not
/// reorder); the order of the additions is fixed, so results are deterministic.
#[inline]
pub fn dot(a: &[f64], b: &[f64]) -> f64 {
    let n = a.len().min(b.len());
    let (a, b) = (&a[..n], &b[..n]);
    let (ca, cb) = (a.chunks_exact(4), b.chunks_exact(4));
    let (ra, rb) = (ca.remainder(), cb.remainder());
    let mut acc = [0.0f64; 4];
    for (x, y) in ca.zip(cb) {
        for k in 0..4 {
            acc[k] += x[k] * y[k];
        }
    }
    let mut s = (acc[0] + acc[2]) + (acc[1] + acc[3]);
    for (x, y) in ra.iter().zip(rb) {
        s += x * y;
    }
    s
}

/// Averages the two triangles of the `n x n` block so that it is exactly symmetric.
pub fn symmetrise(a: &mut [f64], ld: usize, n: usize) {
    for j in 0..n {
        for i in j + 1..n {
            let v = 0.5 * (a[i + j * ld] + a[j + i * ld]);
            a[i + j * ld] = v;
            a[j + i * ld] = v;
        }
    }
}

/// Copies the lower triangle of the `n x n` block onto the upper one.
pub fn mirror_lower(a: &mut [f64], ld: usize, n: usize) {
    for j in 0..n {
        for i in j + 1..n {
            a[j + i * ld] = a[i + j * ld];
        }
    }
}

/// Symmetric rank-one update `A += c v v^T` of the full `n x n` block, column by column
/// (contiguous memory). Each entry gets `c (v_i v_j)`, the same number for `(i, j)` and
/// `(j, i)`, so a symmetric `A` stays exactly symmetric.
pub fn sym_rank1(a: &mut [f64], ld: usize, n: usize, c: f64, v: &[f64]) {
    for j in 0..n {
        let vj = v[j];
        let col = &mut a[j * ld..j * ld + n];
        for (aij, &vi) in col.iter_mut().zip(&v[..n]) {
            *aij += c * (vi * vj);
        }
    }
}

/// Updates a lower Cholesky factor in place so that `L L^T` becomes `L L^T + v v^T`
/// (`v` is destroyed). Stable (Givens-like rotations), `O(n^2)`.
pub fn cholesky_rank1_update(l: &mut [f64], ld: usize, n: usize, v: &mut [f64]) {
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

/// Swaps rows and columns `i` and `j` of the full `n x n` block (a symmetric permutation).
pub fn swap_sym(a: &mut [f64], ld: usize, n: usize, i: usize, j: usize) {
    if i == j {
        return;
    }
    for k in 0..n {
        a.swap(i + k * ld, j + k * ld);
    }
    for k in 0..n {
        a.swap(k + i * ld, k + j * ld);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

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
        assert!(cholesky(&mut l, n, n));
        let mut inv = vec![0.0; n * n];
        inverse_from_cholesky(&l, n, n, &mut inv, n);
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
        assert!(cholesky(&mut l, n, n));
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
        assert!(cholesky(&mut l, n, n));
        let v: Vec<f64> = (0..n).map(|i| 0.3 * i as f64 - 0.5).collect();
        let mut w = v.clone();
        cholesky_rank1_update(&mut l, n, n, &mut w);
        sym_rank1(&mut a, n, n, 1.0, &v);
        let mut l2 = a.clone();
        assert!(cholesky(&mut l2, n, n));
        for j in 0..n {
            for i in j..n {
                assert!((l[i + j * n] - l2[i + j * n]).abs() < 1e-12);
            }
        }
    }

    #[test]
    fn not_positive_definite_is_reported() {
        let mut a = vec![1.0, 2.0, 2.0, 1.0];
        assert!(!cholesky(&mut a, 2, 2));
    }
}
