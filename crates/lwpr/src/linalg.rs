//! Small dense kernels on slices: dot products with four accumulators (for instruction
//! level parallelism in the hot loops) and the Cholesky factor `D = M^T M` of a
//! distance metric.

/// `a . b` over the common length, with four independent accumulators.
#[inline]
pub(crate) fn dot(a: &[f64], b: &[f64]) -> f64 {
    let n = a.len().min(b.len());
    let (a, b) = (&a[..n], &b[..n]);
    let mut acc = [0.0f64; 4];
    let mut ca = a.chunks_exact(4);
    let mut cb = b.chunks_exact(4);
    for (x, y) in (&mut ca).zip(&mut cb) {
        acc[0] += x[0] * y[0];
        acc[1] += x[1] * y[1];
        acc[2] += x[2] * y[2];
        acc[3] += x[3] * y[3];
    }
    let mut s = (acc[0] + acc[1]) + (acc[2] + acc[3]);
    for (x, y) in ca.remainder().iter().zip(cb.remainder()) {
        s += x * y;
    }
    s
}

/// `sum_i d_i (x_i s_i - c_i)^2`: the squared distance under a diagonal metric of the
/// input `x` scaled by `s` (the inverse normalisation) from the centre `c`.
#[inline(always)]
pub(crate) fn diag_quadratic(x: &[f64], s: &[f64], c: &[f64], d: &[f64]) -> f64 {
    let n = x.len();
    let (s, c, d) = (&s[..n], &c[..n], &d[..n]);
    let mut acc = [0.0f64; 4];
    let full = n - n % 4;
    let mut i = 0;
    while i < full {
        for l in 0..4 {
            let dx = x[i + l] * s[i + l] - c[i + l];
            acc[l] += d[i + l] * dx * dx;
        }
        i += 4;
    }
    let mut q = (acc[0] + acc[1]) + (acc[2] + acc[3]);
    while i < n {
        let dx = x[i] * s[i] - c[i];
        q += d[i] * dx * dx;
        i += 1;
    }
    q
}

/// `sum_i b_i (x_i s_i - m_i)`: a linear model evaluated at the scaled input.
#[inline]
pub(crate) fn affine_dot(x: &[f64], s: &[f64], m: &[f64], b: &[f64]) -> f64 {
    let n = x.len();
    let (s, m, b) = (&s[..n], &m[..n], &b[..n]);
    let mut acc = [0.0f64; 4];
    let full = n - n % 4;
    let mut i = 0;
    while i < full {
        for l in 0..4 {
            acc[l] += b[i + l] * (x[i + l] * s[i + l] - m[i + l]);
        }
        i += 4;
    }
    let mut y = (acc[0] + acc[1]) + (acc[2] + acc[3]);
    while i < n {
        y += b[i] * (x[i] * s[i] - m[i]);
        i += 1;
    }
    y
}

/// `||M (x s - c)||^2` for an upper-triangular `M` (row-major `n x n`): the squared
/// distance under the full metric `D = M^T M`, in O(n^2 / 2) without scratch.
#[inline(always)]
pub(crate) fn full_quadratic(x: &[f64], s: &[f64], c: &[f64], m: &[f64]) -> f64 {
    let n = x.len();
    let mut q = 0.0;
    for r in 0..n {
        let row = &m[r * n..(r + 1) * n];
        let mut t = 0.0;
        for i in r..n {
            t += row[i] * (x[i] * s[i] - c[i]);
        }
        q += t * t;
    }
    q
}

/// Upper-triangular `M` with `D = M^T M` for a symmetric positive definite `D`
/// (row-major `n x n`); `None` if `D` is not positive definite.
pub(crate) fn cholesky_upper(d: &[f64], n: usize) -> Option<Vec<f64>> {
    let mut m = vec![0.0; n * n];
    for j in 0..n {
        // M_jj^2 = D_jj - sum_{k<j} M_kj^2
        let mut s = d[j * n + j];
        for k in 0..j {
            s -= m[k * n + j] * m[k * n + j];
        }
        if !(s > 0.0 && s.is_finite()) {
            return None;
        }
        let mjj = s.sqrt();
        m[j * n + j] = mjj;
        for i in j + 1..n {
            // D_ji = sum_{k<=j} M_kj M_ki
            let mut t = d[j * n + i];
            for k in 0..j {
                t -= m[k * n + j] * m[k * n + i];
            }
            m[j * n + i] = t / mjj;
        }
    }
    Some(m)
}

/// `D = M^T M` (full symmetric, row-major) from an upper-triangular `M`.
pub(crate) fn gram_upper(m: &[f64], d: &mut [f64], n: usize) {
    for i in 0..n {
        for j in i..n {
            let mut s = 0.0;
            for k in 0..=i {
                s += m[k * n + i] * m[k * n + j];
            }
            d[i * n + j] = s;
            d[j * n + i] = s;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cholesky_round_trip() {
        let d = [4.0, 2.0, 0.4, 2.0, 5.0, 1.0, 0.4, 1.0, 3.0];
        let m = cholesky_upper(&d, 3).unwrap();
        let mut back = [0.0; 9];
        gram_upper(&m, &mut back, 3);
        for (a, b) in d.iter().zip(&back) {
            assert!((a - b).abs() < 1e-12);
        }
        assert!(cholesky_upper(&[1.0, 2.0, 2.0, 1.0], 2).is_none());
    }

    #[test]
    fn kernels_agree_with_naive_sums() {
        let x: Vec<f64> = (0..7).map(|i| 0.3 * i as f64 - 1.0).collect();
        let s = vec![0.5; 7];
        let c: Vec<f64> = (0..7).map(|i| 0.1 * i as f64).collect();
        let d: Vec<f64> = (0..7).map(|i| 1.0 + i as f64).collect();
        let naive: f64 = (0..7).map(|i| d[i] * (x[i] * s[i] - c[i]).powi(2)).sum();
        assert!((diag_quadratic(&x, &s, &c, &d) - naive).abs() < 1e-12);
        let naive: f64 = (0..7).map(|i| d[i] * (x[i] * s[i] - c[i])).sum();
        assert!((affine_dot(&x, &s, &c, &d) - naive).abs() < 1e-12);
        assert!((dot(&x, &d) - x.iter().zip(&d).map(|(a, b)| a * b).sum::<f64>()).abs() < 1e-12);
        // full metric with a diagonal M equals the diagonal form with D = M^2
        let mut m = vec![0.0; 49];
        for i in 0..7 {
            m[i * 7 + i] = d[i].sqrt();
        }
        assert!((full_quadratic(&x, &s, &c, &m) - diag_quadratic(&x, &s, &c, &d)).abs() < 1e-12);
    }
}
