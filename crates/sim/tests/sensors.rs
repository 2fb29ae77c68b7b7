#![allow(clippy::needless_range_loop)]
//! Sensors: encoder quantisation, the Butterworth filter's cut-off, noise determinism and
//! differentiated velocity.

use invdyn_dynamics::Model;
use invdyn_sim::butterworth::Butterworth2;
use invdyn_sim::{Measurement, SensorConfig, Sensors};

#[test]
fn quantisation_step_is_one_encoder_count() {
    let crs = Model::load("crs_a460").unwrap();
    let cfg = SensorConfig {
        ideal: false,
        quantize: true,
        ..Default::default()
    };
    let s = Sensors::new(&crs, 1e-3, cfg).unwrap();
    for (i, j) in crs.joints().iter().enumerate() {
        let m = j.motor.unwrap();
        let want =
            2.0 * std::f64::consts::PI / (4.0 * m.encoder_lines as f64 * j.drive.gear_ratio.abs());
        assert!((s.quantization_step()[i] - want).abs() < 1e-18, "joint {i}");
    }
    // Readings are whole counts, at most one step below the truth.
    let mut s = Sensors::new(
        &crs,
        1e-3,
        SensorConfig {
            ideal: false,
            quantize: true,
            ..Default::default()
        },
    )
    .unwrap();
    let mut m = Measurement::zeros(6);
    let q = [0.123456789, -1.0, 0.5, 2.0, -0.3, 1e-7];
    s.measure(&q, &[0.0; 6], &[0.0; 6], &mut m).unwrap();
    for i in 0..6 {
        let step = s.quantization_step()[i];
        let counts = m.q[i] / step;
        assert!((counts - counts.round()).abs() < 1e-6, "not a whole count");
        assert!(m.q[i] <= q[i] && q[i] - m.q[i] < step);
    }
    // The Puma has no encoders in its file: quantising needs explicit counts.
    let puma = Model::load("puma560").unwrap();
    let e = Sensors::new(
        &puma,
        1e-3,
        SensorConfig {
            ideal: false,
            quantize: true,
            ..Default::default()
        },
    )
    .unwrap_err();
    assert!(e.to_string().contains("counts_per_rev"), "{e}");
    let ok = SensorConfig {
        ideal: false,
        quantize: true,
        counts_per_rev: Some(vec![1e5; 6]),
        ..Default::default()
    };
    assert!(Sensors::new(&puma, 1e-3, ok).is_ok());
}

#[test]
fn butterworth_gain_is_minus_3_db_at_cutoff() {
    let fs = 1000.0;
    for fc in [5.0, 20.0, 50.0, 200.0] {
        let mut f = Butterworth2::new(fc, fs).unwrap();
        // Measured: steady-state amplitude of a unit sinusoid at the cut-off.
        let n = (20.0 * fs / fc) as usize + 4000;
        let mut peak = 0.0f64;
        for k in 0..n {
            let y = f.filter((2.0 * std::f64::consts::PI * fc * k as f64 / fs).sin());
            if k > n / 2 {
                peak = peak.max(y.abs());
            }
        }
        let db = 20.0 * peak.log10();
        assert!((db + 3.0103).abs() < 0.5, "fc {fc}: measured {db} dB");
        let analytic = f.gain(fc, fs);
        assert!(
            (analytic - std::f64::consts::FRAC_1_SQRT_2).abs() < 1e-12,
            "fc {fc}: analytic gain {analytic}"
        );
        // Low frequencies pass, high ones are cut (second order: -40 dB/decade).
        assert!((f.gain(fc / 100.0, fs) - 1.0).abs() < 1e-3);
        if 10.0 * fc < fs / 2.0 {
            assert!(f.gain(10.0 * fc, fs) < 0.012);
        }
    }
    assert!(Butterworth2::new(600.0, 1000.0).is_err());
    assert!(Butterworth2::new(-1.0, 1000.0).is_err());
}

#[test]
fn filtered_differences_track_velocity_and_noise_is_seeded() {
    let crs = Model::load("crs_a460").unwrap();
    let cfg = SensorConfig {
        ideal: false,
        quantize: true,
        cutoff_hz: Some(30.0),
        noise_std: 0.0,
        ..Default::default()
    };
    let mut s = Sensors::new(&crs, 1e-3, cfg).unwrap();
    let mut m = Measurement::zeros(6);
    // q = 0.5 sin(2 pi 0.5 t): the estimate follows qd within a small lag error.
    let w = std::f64::consts::PI;
    let mut worst = 0.0f64;
    for k in 0..4000 {
        let t = k as f64 * 1e-3;
        let q = [0.5 * (w * t).sin(); 6];
        let qd = [0.5 * w * (w * t).cos(); 6];
        s.measure(&q, &qd, &[0.0; 6], &mut m).unwrap();
        if k > 500 {
            worst = worst.max((m.qd[0] - qd[0]).abs());
        }
    }
    // Peak velocity 1.57 rad/s; a 30 Hz second-order filter lags by ~7.5 ms: error ~0.04.
    assert!(worst < 0.06, "velocity error {worst}");
    // Noise: same seed, same readings; another seed, other readings.
    let noisy = |seed| {
        let cfg = SensorConfig {
            ideal: false,
            noise_std: 1e-3,
            seed,
            ..Default::default()
        };
        let mut s = Sensors::new(&crs, 1e-3, cfg).unwrap();
        let mut m = Measurement::zeros(6);
        let mut out = Vec::new();
        for _ in 0..10 {
            s.measure(&[0.1; 6], &[0.0; 6], &[0.0; 6], &mut m).unwrap();
            out.extend_from_slice(&m.q);
        }
        out
    };
    assert_eq!(noisy(7), noisy(7));
    assert_ne!(noisy(7), noisy(8));
    let sd = {
        let v = noisy(3);
        let mean = v.iter().sum::<f64>() / v.len() as f64;
        (v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / v.len() as f64).sqrt()
    };
    assert!(sd > 5e-4 && sd < 2e-3, "noise sd {sd}");
    // Ideal sensors pass the truth through.
    let mut ideal = Sensors::new(&crs, 1e-3, SensorConfig::default()).unwrap();
    ideal
        .measure(&[0.1; 6], &[0.2; 6], &[0.3; 6], &mut m)
        .unwrap();
    assert_eq!((m.q[0], m.qd[0], m.qdd[0]), (0.1, 0.2, 0.3));
    assert!(
        ideal
            .measure(&[0.1; 5], &[0.2; 6], &[0.3; 6], &mut m)
            .is_err()
    );
}
