//! The synthetic arm data shared by the benches.

use nalgebra::DMatrix;

/// Inputs (q, qd, qdd of `joints` joints) at `n` pseudo-random times, and targets.
pub fn data(joints: usize, n: usize, seed: u64) -> (DMatrix<f64>, DMatrix<f64>) {
    let mut s = seed;
    let mut next = || {
        s = s
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (s >> 11) as f64 / (1u64 << 53) as f64
    };
    let params: Vec<[f64; 6]> = (0..joints)
        .map(|i| {
            let base = [1.0, 1.7, 2.9];
            [
                0.3 + 0.6 * next(),
                base[i % 3] * (0.9 + 0.2 * next()),
                std::f64::consts::TAU * next(),
                0.3 + 0.6 * next(),
                base[(i + 1) % 3] * (0.9 + 0.2 * next()),
                std::f64::consts::TAU * next(),
            ]
        })
        .collect();
    let d = 3 * joints;
    let mut x = DMatrix::zeros(n, d);
    let mut y = DMatrix::zeros(n, 1);
    for r in 0..n {
        let t = 1000.0 * next();
        for (i, p) in params.iter().enumerate() {
            let (mut q, mut qd, mut qdd) = (0.0, 0.0, 0.0);
            for (a, w, ph) in [(p[0], p[1], p[2]), (p[3], p[4], p[5])] {
                q += a * (w * t + ph).sin();
                qd += a * w * (w * t + ph).cos();
                qdd -= a * w * w * (w * t + ph).sin();
            }
            x[(r, i)] = q;
            x[(r, joints + i)] = qd;
            x[(r, 2 * joints + i)] = qdd;
        }
        let mut v = 0.0;
        for i in 0..joints {
            let j = (i + 1) % joints;
            v += (1.0 + 0.2 * i as f64) * x[(r, i)].sin()
                + 0.5 * x[(r, 2 * joints + i)] * (1.0 + 0.5 * x[(r, j)].cos())
                + 0.1 * x[(r, joints + i)] * x[(r, joints + j)];
        }
        y[(r, 0)] = v;
    }
    (x, y)
}
