//! Synthetic inverse-dynamics data for the benchmarks: a smooth `n`-DOF "arm" driven
//! along a sum-of-sinusoids trajectory, sampled at 100 Hz. Inputs are `(q, qd, qdd)`
//! (`3 n` values), outputs `n` torques from an inertia-like, Coriolis-like, gravity-like
//! and friction-like term. The crate knows nothing of robots; this only imitates the
//! shape of the thesis' data (Fig. 5.8: 2k..14k points of a 6-DOF arm).

/// `(inputs, outputs)` of `len` consecutive samples of an `n`-DOF trajectory.
pub fn trajectory(n: usize, len: usize) -> Vec<(Vec<f64>, Vec<f64>)> {
    let dt = 0.01;
    // three incommensurate harmonics per joint
    let harm: Vec<[(f64, f64, f64); 3]> = (0..n)
        .map(|i| {
            let f = i as f64;
            [
                (0.8 / (1.0 + 0.1 * f), 0.31 + 0.07 * f, 0.3 * f),
                (0.4, 0.83 + 0.05 * f, 1.1 + f),
                (0.2, 1.71 - 0.03 * f, 2.0 * f),
            ]
        })
        .collect();
    (0..len)
        .map(|s| {
            let t = s as f64 * dt;
            let mut q = vec![0.0; n];
            let mut qd = vec![0.0; n];
            let mut qdd = vec![0.0; n];
            for i in 0..n {
                for &(a, w, p) in &harm[i] {
                    q[i] += a * (w * t + p).sin();
                    qd[i] += a * w * (w * t + p).cos();
                    qdd[i] -= a * w * w * (w * t + p).sin();
                }
            }
            let mut tau = vec![0.0; n];
            let mut cum = 0.0;
            for i in 0..n {
                cum += q[i];
                let mut m = 0.0;
                let mut c = 0.0;
                for j in 0..n {
                    let mij = if i == j {
                        1.0 + 0.2 * q[(i + 1) % n].cos()
                    } else {
                        0.0
                    } + 0.3 * (q[i] - q[j]).cos() / (1.0 + (i as f64 - j as f64).abs());
                    m += mij * qdd[j];
                    c += 0.1 * (q[i] - q[j]).sin() * qd[j] * qd[j];
                }
                let g = 4.9 * cum.cos() / (1.0 + i as f64);
                let fr = 0.3 * qd[i] + 0.1 * (10.0 * qd[i]).tanh();
                tau[i] = m + c + g + fr;
            }
            let mut x = q;
            x.extend_from_slice(&qd);
            x.extend_from_slice(&qdd);
            (x, tau)
        })
        .collect()
}

/// Per-column standard deviations of the inputs (for `norm_in = "std"`).
pub fn input_std(data: &[(Vec<f64>, Vec<f64>)]) -> Vec<f64> {
    let d = data[0].0.len();
    let n = data.len() as f64;
    (0..d)
        .map(|k| {
            let mean = data.iter().map(|r| r.0[k]).sum::<f64>() / n;
            (data.iter().map(|r| (r.0[k] - mean).powi(2)).sum::<f64>() / n).sqrt()
        })
        .collect()
}
