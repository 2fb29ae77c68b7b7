//! Small dense linear-algebra kernels on column-major buffers with a leading dimension
//! (the Cholesky factor and its solves are in [`crate::cholesky`]).
//!
//! The models keep their matrices in preallocated `Vec<f64>` buffers of a fixed capacity
//! and work on the leading `n x n` block; element `(i, j)` of a buffer with leading
//! dimension `ld` is `a[i + j * ld]`. None of these functions allocates, which is what
//! lets `update`, `predict` and the hyperparameter steps run allocation-free.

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
