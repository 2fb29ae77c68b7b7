//! Several passes over 21-input robot data agree with the reference library (issue 15).
//!
//! The data: inverse dynamics of a 7-link planar arm in a vertical plane (rigid-body
//! torques by Newton-Euler, gravity included; inputs `[q, qd, qdd]`, 21 of them) along
//! motor-babbling trajectories (per joint a sum of sinusoids of random frequency,
//! amplitude and phase, new ones every segment), with noise on inputs and torques.
//! Every fifth sample is held out for testing. Five passes: the first in file order,
//! the later ones reshuffled, as `invdyn fit --epochs 5` trains.
//!
//! From the second pass on, samples are revisited, and young receptive fields then see a
//! leverage `h > 1` in the distance-metric update. The reference keeps updating its
//! gradient traces there with the factor `1 / (1 - h)`; this crate used to skip them,
//! which left pass 1 identical but made pass 2 diverge from the reference and end several
//! times worse on some shuffles (on this data, mean nMSE of the two torques after pass 2
//! 0.048 where the reference has 0.011 with seed 1; after pass 5 0.133 where it has 0.049
//! with seed 2, the torque of joint 4 0.178 instead of 0.0071). Since the fix the two
//! agree to the printed digits, pass by pass. The numbers of the reference, run on
//! exactly these samples and orders, are stored in
//! `tests/data/lwpr_multipass_reference.json` (how they were made is written in that
//! file); this test needs no C library. The ignored test `dump_multipass_data` writes
//! the data (CSV) and the orders for such a run.

mod common;

use std::f64::consts::PI;

use common::Rng;
use invdyn_lwpr::{Lwpr, LwprConfig, MatrixSpec, NormSpec};

const JOINTS: usize = 7;
const N_IN: usize = 3 * JOINTS;
/// The torques in the data (all 7 joints).
const TARGETS: [usize; 7] = [0, 1, 2, 3, 4, 5, 6];
/// The torques learned (of `TARGETS`): joints 3 and 4, the two whose multi-pass results
/// the former `h >= 1` guard changed most (outputs are learned independently, in both
/// libraries, so a subset is learned exactly as within all seven).
const LEARNED: [usize; 2] = [2, 3];
const SEGMENTS: usize = 25;
/// Samples per segment (20 s at 50 Hz).
const PER_SEGMENT: usize = 1000;
const PASSES: usize = 5;
/// Shuffle seeds of passes 2 to 5.
const SEEDS: [u64; 2] = [1, 2];

/// Link lengths, masses, centre-of-mass distances along the link and inertias about
/// the centre of mass: a 7-link arm of about a metre and 15 kg.
const LEN: [f64; JOINTS] = [0.30, 0.28, 0.24, 0.20, 0.12, 0.08, 0.06];
const MASS: [f64; JOINTS] = [4.0, 3.5, 2.5, 2.0, 1.2, 0.8, 0.5];
const COM: [f64; JOINTS] = [0.15, 0.13, 0.12, 0.10, 0.06, 0.04, 0.03];
const INERTIA: [f64; JOINTS] = [0.030, 0.025, 0.012, 0.007, 0.002, 0.0008, 0.0003];
const GRAVITY: f64 = 9.81;

/// Joint torques of the planar arm (joint axes normal to the plane, gravity along -y):
/// Newton-Euler in 2-D, forward for the accelerations, backward for forces and moments.
fn torques(q: &[f64], qd: &[f64], qdd: &[f64]) -> [f64; JOINTS] {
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

/// Training and test rows `[x (21), y (targets)]` of motor babbling, in file order.
fn babbling() -> (Vec<Vec<f64>>, Vec<Vec<f64>>) {
    let mut rng = Rng::new(15);
    let lim = [2.9, 2.0, 2.9, 2.0, 2.9, 2.0, 3.0];
    let mut clean = Vec::with_capacity(SEGMENTS * PER_SEGMENT);
    for _ in 0..SEGMENTS {
        // per joint: offset and 4 sinusoids (0.05 to 0.6 Hz)
        let joints: Vec<(f64, Vec<[f64; 3]>)> = (0..JOINTS)
            .map(|j| {
                let c = (0..4)
                    .map(|k| {
                        let w = 2.0 * PI * rng.range(0.05, 0.6);
                        let a = rng.range(0.1, 0.35) * lim[j] / (1.0 + 0.5 * k as f64);
                        [w, a, rng.range(0.0, 2.0 * PI)]
                    })
                    .collect();
                (rng.range(-0.3, 0.3) * lim[j], c)
            })
            .collect();
        for s in 0..PER_SEGMENT {
            let t = s as f64 * 0.02;
            let mut x = vec![0.0; N_IN];
            for (j, (off, c)) in joints.iter().enumerate() {
                x[j] = off + c.iter().map(|[w, a, p]| a * (w * t + p).sin()).sum::<f64>();
                x[JOINTS + j] = c
                    .iter()
                    .map(|[w, a, p]| a * w * (w * t + p).cos())
                    .sum::<f64>();
                x[2 * JOINTS + j] = c
                    .iter()
                    .map(|[w, a, p]| -a * w * w * (w * t + p).sin())
                    .sum::<f64>();
            }
            let tau = torques(&x[..JOINTS], &x[JOINTS..2 * JOINTS], &x[2 * JOINTS..]);
            x.extend(TARGETS.iter().map(|&j| tau[j]));
            clean.push(x);
        }
    }
    // noise: 1 % of each input's spread, 3 % of each torque's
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
fn column_std(rows: &[Vec<f64>]) -> Vec<f64> {
    let n = rows.len() as f64;
    (0..rows[0].len())
        .map(|c| {
            let m = rows.iter().map(|r| r[c]).sum::<f64>() / n;
            (rows.iter().map(|r| (r[c] - m).powi(2)).sum::<f64>() / n).sqrt()
        })
        .collect()
}

/// The training order of all passes: file order, then reshuffled (Fisher-Yates).
fn order(n: usize, seed: u64) -> Vec<usize> {
    let mut rng = Rng::new(seed);
    let mut idx: Vec<usize> = (0..n).collect();
    let mut all = idx.clone();
    for _ in 1..PASSES {
        for i in (1..n).rev() {
            let j = (rng.next_u64() % (i as u64 + 1)) as usize;
            idx.swap(i, j);
        }
        all.extend_from_slice(&idx);
    }
    all
}

/// The configuration of the runs (the reference's defaults otherwise).
fn config(train: &[Vec<f64>]) -> LwprConfig {
    let sd = column_std(train);
    LwprConfig {
        init_d: MatrixSpec::Scalar(0.3),
        init_alpha: MatrixSpec::Scalar(50.0),
        w_gen: 0.1,
        norm_in: NormSpec::List(sd[..N_IN].to_vec()),
        norm_out: NormSpec::List(LEARNED.iter().map(|&t| sd[N_IN + t]).collect()),
        // the reference's capacity: unbounded RFs, n_in projections
        max_rfs: 5000,
        max_projections: Some(N_IN),
        ..LwprConfig::default()
    }
}

/// Per pass: nMSE of every target on the test rows and RFs per output.
struct Pass {
    nmse: Vec<f64>,
    rfs: Vec<usize>,
}

fn run(train: &[Vec<f64>], test: &[Vec<f64>], seed: u64) -> Vec<Pass> {
    let k = LEARNED.len();
    let mut model = Lwpr::new(config(train), N_IN, k).unwrap();
    let sd = column_std(test);
    let var: Vec<f64> = LEARNED.iter().map(|&t| sd[N_IN + t].powi(2)).collect();
    let mut passes = Vec::new();
    let (mut y, mut target) = (vec![0.0; k], vec![0.0; k]);
    for (u, &r) in order(train.len(), seed).iter().enumerate() {
        for (j, &t) in LEARNED.iter().enumerate() {
            target[j] = train[r][N_IN + t];
        }
        model.update(&train[r][..N_IN], &target).unwrap();
        if (u + 1) % train.len() == 0 {
            let mut sq = vec![0.0; k];
            for row in test {
                model.predict(&row[..N_IN], &mut y).unwrap();
                for (j, &t) in LEARNED.iter().enumerate() {
                    sq[j] += (y[j] - row[N_IN + t]).powi(2);
                }
            }
            let stats = model.stats();
            assert!(!stats.capacity_reached);
            passes.push(Pass {
                nmse: (0..k).map(|j| sq[j] / test.len() as f64 / var[j]).collect(),
                rfs: model.rfs_per_output(),
            });
        }
    }
    passes
}

fn mean(v: &[f64]) -> f64 {
    v.iter().sum::<f64>() / v.len() as f64
}

#[test]
fn five_passes_match_the_reference_library() {
    let (train, test) = babbling();
    let text = include_str!("data/lwpr_multipass_reference.json");
    let reference: serde_json::Value = serde_json::from_str(text).unwrap();
    for seed in SEEDS {
        let passes = run(&train, &test, seed);
        let refs = reference["runs"][seed.to_string()].as_array().unwrap();
        assert_eq!(refs.len(), PASSES);
        for (p, (ours, theirs)) in passes.iter().zip(refs).enumerate() {
            let ref_nmse: Vec<f64> = serde_json::from_value(theirs["nmse"].clone()).unwrap();
            let ref_rfs: Vec<usize> = serde_json::from_value(theirs["rfs"].clone()).unwrap();
            let (a, b) = (mean(&ours.nmse), mean(&ref_nmse));
            println!(
                "seed {seed} pass {}: nMSE {:?} (mean {a:.5}), reference {ref_nmse:?} \
                 (mean {b:.5}); RFs {:?}, reference {ref_rfs:?}",
                p + 1,
                ours.nmse,
                ours.rfs
            );
            // issue 15: multi-pass nMSE within 5 % of the reference's
            assert!(
                (a - b).abs() <= 0.05 * b,
                "seed {seed} pass {}: mean nMSE {a} vs the reference's {b}",
                p + 1
            );
            for (j, (&o, &t)) in ours.rfs.iter().zip(&ref_rfs).enumerate() {
                // the same receptive fields, up to rounding-level divergence late on
                let tol = if p == 0 { 0 } else { t / 100 };
                assert!(
                    o.abs_diff(t) <= tol,
                    "seed {seed} pass {} output {j}: {o} RFs vs the reference's {t}",
                    p + 1
                );
            }
        }
        // and the later passes keep learning
        assert!(mean(&passes[PASSES - 1].nmse) < 0.5 * mean(&passes[0].nmse));
    }
}

/// The arm's torques are those of its energy: at rest, the torque is the gradient of the
/// potential energy; a pure acceleration of the last joint alone is resisted by its own
/// inertia about the joint.
#[test]
fn the_planar_arm_is_consistent() {
    let q = [0.3, -0.4, 0.5, 0.2, -0.1, 0.6, -0.2];
    let potential = |q: &[f64]| {
        let (mut th, mut y, mut v) = (0.0, 0.0, 0.0);
        for i in 0..JOINTS {
            th += q[i];
            v += MASS[i] * GRAVITY * (y + COM[i] * th.sin());
            y += LEN[i] * th.sin();
        }
        v
    };
    let tau = torques(&q, &[0.0; JOINTS], &[0.0; JOINTS]);
    for i in 0..JOINTS {
        let (mut a, mut b) = (q, q);
        a[i] += 1e-6;
        b[i] -= 1e-6;
        let g = (potential(&a) - potential(&b)) / 2e-6;
        assert!(
            (tau[i] - g).abs() < 1e-6 * (1.0 + g.abs()),
            "joint {i}: {} vs {g}",
            tau[i]
        );
    }
    // no gravity contribution change: subtract the static torque
    let mut qdd = [0.0; JOINTS];
    qdd[JOINTS - 1] = 1.0;
    let t = torques(&q, &[0.0; JOINTS], &qdd);
    let last = JOINTS - 1;
    let inertia = INERTIA[last] + MASS[last] * COM[last] * COM[last];
    assert!(
        (t[last] - tau[last] - inertia).abs() < 1e-12,
        "{}",
        t[last] - tau[last]
    );
}

/// Writes the data of the runs for the reference library: `train.csv`, `test.csv` (21
/// inputs `x1..x21`, then the torques of the 7 joints `y1..y7`, of which the test
/// learns `y3`, `y4`) and `order_<seed>.txt` (the row indices of all passes, one a
/// line) into the folder named by `LWPR_MULTIPASS_DUMP`.
#[test]
#[ignore = "writes the data for a run of the reference library"]
fn dump_multipass_data() {
    let dir = std::path::PathBuf::from(
        std::env::var("LWPR_MULTIPASS_DUMP").expect("set LWPR_MULTIPASS_DUMP to a folder"),
    );
    let (train, test) = babbling();
    let header: Vec<String> = (1..=N_IN)
        .map(|i| format!("x{i}"))
        .chain((1..=TARGETS.len()).map(|i| format!("y{i}")))
        .collect();
    for (name, rows) in [("train.csv", &train), ("test.csv", &test)] {
        let mut s = header.join(",") + "\n";
        for r in rows.iter() {
            let v: Vec<String> = r.iter().map(|v| format!("{v:?}")).collect();
            s += &(v.join(",") + "\n");
        }
        std::fs::write(dir.join(name), s).unwrap();
    }
    for seed in SEEDS {
        let o: Vec<String> = order(train.len(), seed)
            .iter()
            .map(|i| i.to_string())
            .collect();
        std::fs::write(dir.join(format!("order_{seed}.txt")), o.join("\n") + "\n").unwrap();
    }
}
