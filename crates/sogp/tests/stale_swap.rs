//! Online hyperparameter learning on a streamed, highly correlated signal must not make
//! the predictions worse than not learning at all.
//!
//! The setting of the chapter-6 controller (`ch6-fast`): a 35-BV SOGP on the 9-D input
//! `(q, qd, qdd)` of a 3-joint arm running a periodic figure-8 (updates at 10 Hz), first
//! slowly, then fast; one hyperparameter learning step every 10 updates. The first
//! optimisation can start as soon as 8 samples exist and takes about 200 evaluations, so
//! it finishes long after its data snapshot was taken, here after the trajectory changed.
//! Fitted to the 10 points there were, those hyperparameters are degenerate (noise
//! variance `5e-4` instead of `0.1`, lengthscales up to 140; on the data at swap time
//! an objective of `8e3` against `26` for the hyperparameters in use) and, swapped in,
//! made the one-step-ahead prediction error more than twice that of `optimise = false`
//! for 23 cycles (before the safeguards `validate_swap` and `restart_growth` of
//! `GpConfig`).

mod common;

use common::Rng;
use invdyn_sogp::{GpConfig, Sogp};

/// Joint positions, velocities and accelerations of a figure-8-like periodic motion
/// with period `period` at time `t`.
fn state(t: f64, period: f64) -> [f64; 9] {
    let w = std::f64::consts::TAU / period;
    let amp = [0.3, 0.25, 0.2];
    let harm = [1.0, 2.0, 1.0];
    let phase = [0.0, 0.5, 1.3];
    let centre = [0.0, 1.0, 1.2];
    let mut x = [0.0; 9];
    for j in 0..3 {
        let (a, h) = (amp[j], harm[j] * w);
        let s = h * t + phase[j];
        x[j] = centre[j] + a * s.sin();
        x[3 + j] = a * h * s.cos();
        x[6 + j] = -a * h * h * s.sin();
    }
    x
}

/// A smooth "inverse dynamics" of the state (volts): gravity, inertia, Coriolis and
/// friction-like terms.
fn target(x: &[f64; 9]) -> f64 {
    let (q, qd, qdd) = (&x[0..3], &x[3..6], &x[6..9]);
    3.0 * q[1].cos()
        + 1.5 * (q[1] + q[2]).cos()
        + (2.0 + 0.5 * q[2].cos()) * qdd[0]
        + 0.8 * qdd[1] * (q[1] - q[2]).cos()
        + 0.6 * qd[0] * qd[1] * q[2].sin()
        + 0.9 * qd[0].signum() * (1.0 - (-20.0 * qd[0].abs()).exp())
        + 1.2 * qd[1]
}

/// Streams the task through a SOGP; returns the RMS one-step-ahead prediction error
/// (predict, then update, as the controller does) of every cycle of the fast phase, and
/// the number of hyperparameter swaps.
fn run(cfg: GpConfig) -> (Vec<f64>, u64) {
    let (slow, fast): (f64, f64) = (8.0, 5.0);
    let (slow_cycles, fast_cycles) = (20, 60);
    let dt: f64 = 0.1;
    let mut gp = Sogp::new(cfg, 9, 1).unwrap();
    let mut rng = Rng::new(3);
    let mut k = 0usize;
    let mut per_cycle = Vec::new();
    for (period, cycles, record) in [(slow, slow_cycles, false), (fast, fast_cycles, true)] {
        let steps = (period / dt).round() as usize;
        for _ in 0..cycles {
            let mut se = 0.0;
            for i in 0..steps {
                let x = state(i as f64 * dt, period);
                let y = target(&x) + 0.02 * rng.normal();
                let mut m = [0.0];
                gp.predict_mean(&x, &mut m).unwrap();
                se += (m[0] - target(&x)).powi(2);
                gp.update(&x, &[y]).unwrap();
                k += 1;
                if k.is_multiple_of(10) {
                    gp.learn_step();
                }
            }
            if record {
                per_cycle.push((se / steps as f64).sqrt());
            }
        }
    }
    let st = &gp.stats().outputs[0];
    eprintln!(
        "runs {} swaps {} last check (new, current) {:?}; sn2 {:.3e} sf2 {:.3e} l {:?}",
        st.learning_runs,
        st.counters.swaps,
        gp.learner(0).and_then(|l| l.last_check()),
        st.hyperparameters.noise_variance(),
        st.hyperparameters.signal_variance(),
        st.hyperparameters
            .lengthscales()
            .iter()
            .map(|l| format!("{l:.2}"))
            .collect::<Vec<_>>()
    );
    (per_cycle, st.counters.swaps)
}

fn config(optimise: bool, validate_swap: bool, restart_growth: f64) -> GpConfig {
    GpConfig {
        capacity: Some(35),
        window: Some(100),
        optimise,
        validate_swap,
        restart_growth,
        // One whole evaluation per learning step, as in the run this test reproduces.
        learn_step_flops: 0,
        ..GpConfig::default()
    }
}

/// Mean and maximum of the per-cycle errors, skipping the first 5 fast cycles (the
/// model is still adapting to the faster motion).
fn summary(name: &str, e: &[f64]) -> (f64, f64) {
    let e = &e[5..];
    let mean = e.iter().sum::<f64>() / e.len() as f64;
    let max = e.iter().cloned().fold(0.0, f64::max);
    eprintln!(
        "{name}: mean {mean:.4}, max {max:.4}, per cycle {:?}",
        e.iter().map(|v| format!("{v:.3}")).collect::<Vec<_>>()
    );
    (mean, max)
}

#[test]
fn online_learning_on_a_correlated_stream_does_not_degrade_predictions() {
    let (fixed_mean, fixed_max) = summary("optimise = false", &run(config(false, true, 2.0)).0);
    // The defaults (both safeguards) and each safeguard on its own. Without either
    // (`validate_swap = false`, `restart_growth = 0`), the first swap raised the error
    // from 0.05 to 0.12 for 23 cycles (mean 0.056 against 0.032, max 0.118 against 0.049).
    for (name, validate, growth) in [
        (
            "defaults",
            GpConfig::default().validate_swap,
            GpConfig::default().restart_growth,
        ),
        ("validate_swap only", true, 0.0),
        ("restart_growth only", false, 2.0),
    ] {
        let (e, swaps) = run(config(true, validate, growth));
        let (mean, max) = summary(name, &e);
        assert!(
            mean < 1.1 * fixed_mean && max < 1.2 * fixed_max,
            "{name}: learning made the predictions worse: mean {mean} vs {fixed_mean}, \
             max {max} vs {fixed_max}"
        );
        assert!(swaps >= 1, "{name}: nothing was learned");
    }
}
