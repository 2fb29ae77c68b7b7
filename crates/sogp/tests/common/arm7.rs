//! 21-input robot data for the tests: inverse dynamics of a 7-link planar arm in a
//! vertical plane (rigid-body torques by Newton-Euler, gravity included; inputs
//! `[q, qd, qdd]`) along motor-babbling trajectories (per joint an offset plus four
//! sinusoids of random frequency, amplitude and phase, new ones every segment), with
//! noise on inputs (1 % of each column's spread) and torques (3 %). The same arm and
//! babbling as the multi-pass test of `invdyn-lwpr` (`crates/lwpr/tests/multipass.rs`),
//! at another size and with this crate's test generator. Include it next to `mod common;`
//! with `#[path = "common/arm7.rs"] mod arm7;`.

use std::f64::consts::PI;

use crate::common::Rng;

/// Joints of the arm.
pub const JOINTS: usize = 7;
/// Inputs `[q, qd, qdd]`.
pub const N_IN: usize = 3 * JOINTS;

/// Link lengths, masses, centre-of-mass distances along the link and inertias about
/// the centre of mass: a 7-link arm of about a metre and 15 kg.
const LEN: [f64; JOINTS] = [0.30, 0.28, 0.24, 0.20, 0.12, 0.08, 0.06];
const MASS: [f64; JOINTS] = [4.0, 3.5, 2.5, 2.0, 1.2, 0.8, 0.5];
const COM: [f64; JOINTS] = [0.15, 0.13, 0.12, 0.10, 0.06, 0.04, 0.03];
const INERTIA: [f64; JOINTS] = [0.030, 0.025, 0.012, 0.007, 0.002, 0.0008, 0.0003];
const GRAVITY: f64 = 9.81;
/// Joint ranges of the babbling (rad).
const LIMIT: [f64; JOINTS] = [2.9, 2.0, 2.9, 2.0, 2.9, 2.0, 3.0];

/// Joint torques of the planar arm (joint axes normal to the plane, gravity along -y):
/// Newton-Euler in 2-D, forward for the accelerations, backward for forces and moments.
pub fn torques(q: &[f64], qd: &[f64], qdd: &[f64]) -> [f64; JOINTS] {
    let cross = |a: [f64; 2], b: [f64; 2]| a[0] * b[1] - a[1] * b[0];
    let (mut th, mut w, mut al) = (0.0, 0.0, 0.0);
    let mut a_joint = [0.0, 0.0];
    let mut link = [[0.0; 2]; JOINTS];
    let mut com = [[0.0; 2]; JOINTS];
    let mut force = [[0.0; 2]; JOINTS];
    let mut alpha = [0.0; JOINTS];
    for i in 0..JOINTS {
        th += q[i];
        w += qd[i];
        al += qdd[i];
        let e = [th.cos(), th.sin()];
        let perp = [-e[1], e[0]];
        link[i] = [LEN[i] * e[0], LEN[i] * e[1]];
        com[i] = [COM[i] * e[0], COM[i] * e[1]];
        // a_c = a_joint + alpha x r_c - w^2 r_c
        let ac = [
            a_joint[0] + al * COM[i] * perp[0] - w * w * com[i][0],
            a_joint[1] + al * COM[i] * perp[1] - w * w * com[i][1],
        ];
        force[i] = [MASS[i] * ac[0], MASS[i] * (ac[1] + GRAVITY)];
        alpha[i] = al;
        a_joint = [
            a_joint[0] + al * LEN[i] * perp[0] - w * w * link[i][0],
            a_joint[1] + al * LEN[i] * perp[1] - w * w * link[i][1],
        ];
    }
    let mut tau = [0.0; JOINTS];
    let (mut f_next, mut n_next) = ([0.0, 0.0], 0.0);
    for i in (0..JOINTS).rev() {
        let n = INERTIA[i] * alpha[i] + n_next + cross(com[i], force[i]) + cross(link[i], f_next);
        f_next = [force[i][0] + f_next[0], force[i][1] + f_next[1]];
        n_next = n;
        tau[i] = n;
    }
    tau
}

/// Noisy rows `[x (21), tau (7)]` of `segments` babbling segments of `per_segment`
/// samples at 50 Hz; every fifth row (from the third) is a test row. Returns
/// `(train, test)`.
pub fn babbling(seed: u64, segments: usize, per_segment: usize) -> (Vec<Vec<f64>>, Vec<Vec<f64>>) {
    let mut rng = Rng::new(seed);
    let mut clean = Vec::with_capacity(segments * per_segment);
    for _ in 0..segments {
        // per joint: offset and 4 sinusoids (0.05 to 0.6 Hz)
        let joints: Vec<(f64, Vec<[f64; 3]>)> = (0..JOINTS)
            .map(|j| {
                let c = (0..4)
                    .map(|k| {
                        let w = 2.0 * PI * rng.uniform(0.05, 0.6);
                        let a = rng.uniform(0.1, 0.35) * LIMIT[j] / (1.0 + 0.5 * k as f64);
                        [w, a, rng.uniform(0.0, 2.0 * PI)]
                    })
                    .collect();
                (rng.uniform(-0.3, 0.3) * LIMIT[j], c)
            })
            .collect();
        for s in 0..per_segment {
            let t = s as f64 * 0.02;
            let mut x = vec![0.0; N_IN];
            for (j, (off, c)) in joints.iter().enumerate() {
                for [w, a, p] in c {
                    let (sin, cos) = (w * t + p).sin_cos();
                    x[j] += a * sin;
                    x[JOINTS + j] += a * w * cos;
                    x[2 * JOINTS + j] -= a * w * w * sin;
                }
                x[j] += off;
            }
            let tau = torques(&x[..JOINTS], &x[JOINTS..2 * JOINTS], &x[2 * JOINTS..]);
            x.extend_from_slice(&tau);
            clean.push(x);
        }
    }
    let sd = column_std(&clean);
    let (mut train, mut test) = (Vec::new(), Vec::new());
    for (i, row) in clean.iter().enumerate() {
        let rel = |c: usize| if c < N_IN { 0.01 } else { 0.03 };
        let noisy: Vec<f64> = (0..row.len())
            .map(|c| row[c] + rel(c) * sd[c] * rng.normal())
            .collect();
        if i % 5 == 2 {
            test.push(noisy);
        } else {
            train.push(noisy);
        }
    }
    (train, test)
}

/// Population standard deviation of every column.
pub fn column_std(rows: &[Vec<f64>]) -> Vec<f64> {
    let n = rows.len() as f64;
    (0..rows[0].len())
        .map(|c| {
            let m = rows.iter().map(|r| r[c]).sum::<f64>() / n;
            (rows.iter().map(|r| (r[c] - m).powi(2)).sum::<f64>() / n).sqrt()
        })
        .collect()
}
