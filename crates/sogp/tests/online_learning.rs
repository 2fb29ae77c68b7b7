//! A 35-BV SOGP on a seeded smooth 21-D function (a synthetic "inverse dynamics" of a
//! 7-joint arm: inputs q, qd, qdd along a quasi-periodic trajectory) improves as data
//! grows when its hyperparameters are learned online, in NCG steps on its BVs and
//! window; the failure mode of `docs/algorithms.md`, "SOGP" (getting worse with more data)
//! must not happen.
//!
//! Environment knobs for experiments (release mode is fast):
//! `SOGP21_N` samples (6000), `SOGP21_EVERY` samples per learning step (20),
//! `SOGP21_OBJ` = `vfe` (default) | `dtc` | `fitc` | `exact`. With `exact` (or `fitc`)
//! the learned noise collapses and the nMSE climbs again as data grows.

mod common;

use common::Rng;
use invdyn_sogp::{GpConfig, Sogp};

/// The trajectory and the target function.
struct Task {
    amp: [[f64; 2]; 7],
    freq: [[f64; 2]; 7],
    phase: [[f64; 2]; 7],
    c: [f64; 7],
    d: [f64; 7],
}

impl Task {
    fn new(seed: u64) -> Self {
        let mut r = Rng::new(seed);
        let base = [1.0, 1.7, 2.9];
        let mut t = Task {
            amp: [[0.0; 2]; 7],
            freq: [[0.0; 2]; 7],
            phase: [[0.0; 2]; 7],
            c: [0.0; 7],
            d: [0.0; 7],
        };
        for i in 0..7 {
            for k in 0..2 {
                t.amp[i][k] = r.uniform(0.3, 0.9);
                t.freq[i][k] = base[(i + k) % 3] * r.uniform(0.9, 1.1);
                t.phase[i][k] = r.uniform(0.0, std::f64::consts::TAU);
            }
            t.c[i] = r.uniform(-2.0, 2.0);
            t.d[i] = r.uniform(0.2, 1.0);
        }
        t
    }

    /// Input (q, qd, qdd) at time `t` and the noise-free target.
    fn sample(&self, t: f64, x: &mut [f64; 21]) -> f64 {
        for i in 0..7 {
            let (mut q, mut qd, mut qdd) = (0.0, 0.0, 0.0);
            for k in 0..2 {
                let (a, w, p) = (self.amp[i][k], self.freq[i][k], self.phase[i][k]);
                q += a * (w * t + p).sin();
                qd += a * w * (w * t + p).cos();
                qdd -= a * w * w * (w * t + p).sin();
            }
            x[i] = q;
            x[7 + i] = qd;
            x[14 + i] = qdd;
        }
        let mut y = 0.0;
        for i in 0..7 {
            let j = (i + 1) % 7;
            y += self.c[i] * x[i].sin()
                + self.d[i] * x[14 + i] * (1.0 + 0.5 * x[j].cos())
                + 0.1 * x[7 + i] * x[7 + j];
        }
        y
    }
}

fn nmse(gp: &Sogp, test: &[([f64; 21], f64)], var: f64) -> f64 {
    let mut m = [0.0];
    let mut e = 0.0;
    for (x, y) in test {
        gp.predict_mean(x, &mut m).unwrap();
        e += (m[0] - y).powi(2);
    }
    e / test.len() as f64 / var
}

#[test]
fn sogp_35_bv_21d_improves_with_online_hyperparameter_learning() {
    let task = Task::new(21);
    let mut rng = Rng::new(5);
    let mut x = [0.0; 21];
    let test: Vec<([f64; 21], f64)> = (0..300)
        .map(|_| {
            let y = task.sample(rng.uniform(0.0, 1000.0), &mut x);
            (x, y)
        })
        .collect();
    let mean = test.iter().map(|t| t.1).sum::<f64>() / test.len() as f64;
    let var = test.iter().map(|t| (t.1 - mean).powi(2)).sum::<f64>() / test.len() as f64;
    let sd_noise = 0.05 * var.sqrt();
    let n_total: usize = std::env::var("SOGP21_N")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(6000);
    let learn_every: usize = std::env::var("SOGP21_EVERY")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(20);
    let cfg = GpConfig {
        capacity: Some(35),
        window: Some(60),
        max_iterations: 20,
        // One whole evaluation per step: this test measures learning per sample, not
        // the work budget of a step.
        learn_step_flops: 0,
        learn_objective: match std::env::var("SOGP21_OBJ").as_deref() {
            Ok("exact") => invdyn_sogp::LearnObjective::Exact,
            Ok("fitc") => invdyn_sogp::LearnObjective::Fitc,
            Ok("dtc") => invdyn_sogp::LearnObjective::Dtc,
            _ => invdyn_sogp::LearnObjective::Vfe,
        },
        ..GpConfig::default()
    };
    let mut gp = Sogp::new(cfg, 21, 1).unwrap();
    let mut curve = Vec::new();
    for i in 1..=n_total {
        let y = task.sample(rng.uniform(0.0, 1000.0), &mut x) + sd_noise * rng.normal();
        gp.update(&x, &[y]).unwrap();
        if i % learn_every == 0 {
            gp.learn_step();
        }
        if i % 1000 == 0 {
            let e = nmse(&gp, &test, var);
            let st = &gp.stats().outputs[0];
            eprintln!(
                "{i:6} samples: nMSE {e:.4}  BVs {} runs {} swaps {} sn2 {:.4} sf2 {:.3} l[0..3] {:?}",
                st.basis_vectors,
                st.learning_runs,
                st.counters.swaps,
                st.hyperparameters.noise_variance(),
                st.hyperparameters.signal_variance(),
                &st.hyperparameters.lengthscales()[..3]
            );
            curve.push(e);
        }
    }
    // Checkpoints every 1000 samples; the first learning run completes before 2000.
    let first = curve[1];
    let last = *curve.last().unwrap();
    assert!(
        last < 0.7 * first,
        "nMSE went from {first} (2k samples) to {last}: {curve:?}"
    );
    assert!(curve[2..].iter().all(|&e| e < 1.5 * first), "{curve:?}");
    assert!(last < 0.02, "{curve:?}");
    let st = &gp.stats().outputs[0];
    assert!(st.counters.swaps >= 2 && st.basis_vectors == 35, "{st:?}");
    // The learned noise did not collapse to the floor (it must absorb what 35 BVs miss).
    assert!(st.hyperparameters.noise_variance() > 1e3 * gp.config().noise_floor);
}

/// Thesis 5.3's protocol: initial hyperparameters optimised offline on a batch, the
/// model then learning from an empty posterior. From the fixed defaults (l = 1,
/// sf^2 = 1, sn^2 = 0.1) the same stream learns far less.
#[test]
fn hyperparameters_initialised_offline_on_a_batch_beat_the_fixed_defaults() {
    let task = Task::new(21);
    let mut rng = Rng::new(9);
    let mut x = [0.0; 21];
    let mut draw = |rng: &mut Rng, n: usize| -> Vec<([f64; 21], f64)> {
        (0..n)
            .map(|_| {
                let y = task.sample(rng.uniform(0.0, 1000.0), &mut x);
                (x, y + 0.05 * rng.normal())
            })
            .collect()
    };
    let batch = draw(&mut rng, 1500);
    let stream = draw(&mut rng, 2000);
    let test = draw(&mut rng, 300);
    let mean = test.iter().map(|t| t.1).sum::<f64>() / test.len() as f64;
    let var = test.iter().map(|t| (t.1 - mean).powi(2)).sum::<f64>() / test.len() as f64;
    let bx = nalgebra::DMatrix::from_fn(batch.len(), 21, |i, k| batch[i].0[k]);
    let by = nalgebra::DMatrix::from_fn(batch.len(), 1, |i, _| batch[i].1);
    let cfg = GpConfig {
        capacity: Some(35),
        lengthscales: Some(vec![1.0]),
        signal_variance: Some(1.0),
        noise_variance: Some(0.1),
        optimise: false,
        ..GpConfig::default()
    };
    let mut fixed = Sogp::new(cfg.clone(), 21, 1).unwrap();
    let mut init = Sogp::new(cfg, 21, 1).unwrap();
    let reports = init.initialise_hyperparameters(&bx, &by).unwrap();
    assert_eq!(reports.len(), 1);
    let hp = init.output(0).hyperparameters();
    eprintln!(
        "{reports:?}\nsn2 {} sf2 {} l {:?}",
        hp.noise_variance(),
        hp.signal_variance(),
        hp.lengthscales()
    );
    assert!(
        reports[0].final_nlml < reports[0].initial_nlml,
        "{reports:?}"
    );
    // Nothing of the batch was learned, only hyperparameters.
    assert_eq!(init.output(0).len(), 0);
    for (xi, yi) in &stream {
        fixed.update(xi, &[*yi]).unwrap();
        init.update(xi, &[*yi]).unwrap();
    }
    let (e_fixed, e_init) = (nmse(&fixed, &test, var), nmse(&init, &test, var));
    eprintln!("nMSE after the stream: fixed defaults {e_fixed:.4}, batch-initialised {e_init:.4}");
    assert!(e_init < 0.5 * e_fixed, "{e_init} vs {e_fixed}");
    // Once the model has learned, the initialisation is refused.
    assert!(init.initialise_hyperparameters(&bx, &by).is_err());
    // Too small a batch is an error naming the minimum.
    let mut fresh = Sogp::new(GpConfig::default(), 21, 1).unwrap();
    let small = bx.rows(0, 5).into_owned();
    let err = fresh
        .initialise_hyperparameters(&small, &by.rows(0, 5).into_owned())
        .unwrap_err();
    assert!(err.to_string().contains("16"), "{err}");
}
