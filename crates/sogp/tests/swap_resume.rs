//! A hyperparameter swap in resumable work units ([`SparseOnlineGp::swap_resume`]) gives
//! the posterior of the whole swap ([`SparseOnlineGp::swap_hyperparameters`]), bit for
//! bit, however it is split; samples learned while it is pending are learned again on
//! the new posterior, as if they had come after the swap; a refused swap changes
//! nothing. A posterior broken by round-off is rebuilt the same way, in slices run by
//! the following updates, and ends as sound as one that never broke. SPGP's swap
//! (a posterior rebuilt from its buffer of recent samples) is split likewise.

use invdyn_sogp::{GpConfig, Hyperparameters, Sogp, SparseOnlineGp, Spgp};

const D: usize = 6;

fn sample(i: usize) -> ([f64; D], f64) {
    let t = i as f64 * 0.037;
    let x: [f64; D] = std::array::from_fn(|d| (t * (1.0 + 0.3 * d as f64) + d as f64).sin());
    let y = x[0].sin() + 0.5 * x[1] * x[2] + 0.1 * (7.0 * t).cos();
    (x, y)
}

/// A single-output SOGP (35 BVs, window 60, no learning) after `n` samples.
fn trained(n: usize) -> SparseOnlineGp {
    let cfg = GpConfig {
        capacity: Some(35),
        window: Some(60),
        optimise: false,
        ..GpConfig::default()
    };
    let mut gp = Sogp::new(cfg, D, 1).unwrap();
    for i in 0..n {
        let (x, y) = sample(i);
        gp.update(&x, &[y]).unwrap();
    }
    gp.output(0).clone()
}

/// Other hyperparameters: shorter lengthscales, more signal, less noise.
fn other(gp: &SparseOnlineGp) -> Hyperparameters {
    let mut hp = gp.hyperparameters().clone();
    for l in &mut hp.log_lengthscales {
        *l -= 0.4;
    }
    hp.log_signal += 0.3;
    hp.log_noise_excess -= 1.0;
    hp
}

/// The posterior as bits: predictions (mean and variance) at probe inputs, BV count,
/// update counters.
fn fingerprint(gp: &SparseOnlineGp) -> (Vec<(u64, u64)>, usize, u64, u64) {
    let probes = (0..40).map(|i| {
        let (x, _) = sample(1000 + 7 * i);
        let (m, v) = gp.predict(&x);
        (m.to_bits(), v.to_bits())
    });
    (
        probes.collect(),
        gp.len(),
        gp.counters().updates,
        gp.counters().swaps,
    )
}

#[test]
fn a_split_swap_is_the_whole_swap_bit_for_bit() {
    let base = trained(400);
    let hp = other(&base);
    let mut whole = base.clone();
    assert!(whole.swap_hyperparameters(&hp));
    for budget in [1u64, 5_000, 50_000, u64::MAX] {
        let mut split = base.clone();
        let mut calls = 0;
        let done = loop {
            calls += 1;
            if let Some(done) = split.swap_resume(&hp, budget) {
                break done;
            }
            assert!(calls < 100_000, "budget {budget}: never finishes");
        };
        assert!(done, "budget {budget}");
        assert_eq!(fingerprint(&split), fingerprint(&whole), "budget {budget}");
        assert_eq!(split.hyperparameters(), &hp);
        if budget <= 50_000 {
            assert!(
                calls > 5,
                "budget {budget}: {calls} calls; the work was not split"
            );
        } else {
            assert_eq!(calls, 1);
        }
    }
}

#[test]
fn samples_learned_during_a_swap_are_learned_again_on_the_new_posterior() {
    let base = trained(400);
    let hp = other(&base);
    // Reference: the whole swap on the snapshot, then the later samples online.
    let mut reference = base.clone();
    assert!(reference.swap_hyperparameters(&hp));
    // Split: a few units, a sample, a few units, ..., then the rest at once.
    let mut split = base.clone();
    let mut next = 400;
    for _ in 0..12 {
        assert_eq!(split.swap_resume(&hp, 20_000), None);
        let (x, y) = sample(next);
        split.update(&x, y);
        reference.update(&x, y);
        next += 1;
    }
    assert_eq!(split.swap_resume(&hp, u64::MAX), Some(true));
    assert_eq!(fingerprint(&split), fingerprint(&reference));
    assert_eq!(split.counters().updates, 412);
    assert_eq!(split.window().len(), 60);
    // Learning goes on as usual afterwards.
    for i in next..next + 50 {
        let (x, y) = sample(i);
        split.update(&x, y);
        reference.update(&x, y);
    }
    assert_eq!(fingerprint(&split), fingerprint(&reference));
}

#[test]
fn a_refused_swap_leaves_the_model_as_it_was() {
    let base = trained(300);
    // A noise variance of 1e-300 makes B_w overflow: the swap is refused.
    let mut hp = other(&base);
    hp.log_noise_excess = -690.0;
    hp.noise_floor = 0.0;
    let mut split = base.clone();
    let before = fingerprint(&split);
    let result = loop {
        if let Some(r) = split.swap_resume(&hp, 10_000) {
            break r;
        }
    };
    let mut whole = base.clone();
    assert_eq!(result, whole.swap_hyperparameters(&hp));
    if !result {
        assert_eq!(fingerprint(&split), before);
    }
}

#[test]
fn a_broken_posterior_is_rebuilt_in_slices_by_the_following_updates() {
    let cfg = GpConfig {
        capacity: Some(35),
        window: Some(60),
        optimise: false,
        ..GpConfig::default()
    };
    let mut sound = Sogp::new(cfg, D, 1).unwrap();
    for i in 0..400 {
        let (x, y) = sample(i);
        sound.update(&x, &[y]).unwrap();
    }
    // Break it as round-off would: C far too negative, so that predictive variances
    // come out negative.
    let mut json: serde_json::Value = serde_json::from_str(&sound.to_json().unwrap()).unwrap();
    let c = json["outputs"][0]["c"].as_array_mut().unwrap();
    for v in c.iter_mut() {
        *v = serde_json::json!(v.as_f64().unwrap() * 40.0);
    }
    let mut broken = Sogp::from_json(&json.to_string()).unwrap();
    let (x, _) = sample(400);
    assert!(
        broken.output(0).predict(&x).1 == 0.0,
        "the variance is clamped from below"
    );
    // Reference: the whole rebuild at once, then the samples.
    let mut whole = broken.output(0).clone();
    assert!(whole.rebuild_posterior());
    for i in 400..460 {
        let (x, y) = sample(i);
        broken.update(&x, &[y]).unwrap();
        sound.update(&x, &[y]).unwrap();
        whole.update(&x, y);
    }
    let (b, s) = (broken.output(0), sound.output(0));
    assert_eq!(b.counters().recoveries, 1, "{:?}", b.counters());
    assert_eq!(b.counters().updates, 460);
    assert_eq!(b.window().len(), 60);
    // Sound again: no negative variance, predictions finite.
    let (mut err, mut err_whole, mut scale) = (0.0f64, 0.0f64, 0.0f64);
    for i in 0..40 {
        let (x, y) = sample(2000 + 13 * i);
        let ((mb, vb), (ms, _), (mw, _)) = (b.predict(&x), s.predict(&x), whole.predict(&x));
        assert!(mb.is_finite() && vb >= 0.0);
        err = err.max((mb - ms).abs());
        err_whole = err_whole.max((mw - ms).abs());
        scale = scale.max(y.abs());
    }
    eprintln!(
        "largest difference to the sound model {err} (the whole rebuild: {err_whole}; targets up to {scale})"
    );
    // A rebuild keeps only the BVs and window, so neither matches the model that never
    // broke (here 0.17 for both, targets up to 1.2): the slices must be as good as the
    // whole rebuild.
    assert!(
        err <= 1.25 * err_whole && err < 0.25 * scale,
        "largest difference {err}, whole rebuild {err_whole} (targets up to {scale})"
    );
}

/// An SPGP (10 pseudo-inputs, a buffer that holds every sample, 5 NCG iterations per
/// run) after 300 samples, stepping with `flops` per hyperparameter step (0: whole
/// evaluations and swaps).
fn spgp(flops: u64) -> Spgp {
    let cfg = GpConfig {
        capacity: Some(10),
        window: Some(1000),
        max_iterations: 5,
        learn_step_flops: flops,
        ..GpConfig::default()
    };
    let mut gp = Spgp::new(cfg, D, 1).unwrap();
    for i in 0..300 {
        let (x, y) = sample(i);
        gp.update(&x, &[y]).unwrap();
    }
    gp
}

fn spgp_bits(gp: &Spgp) -> Vec<(u64, u64)> {
    (0..40)
        .map(|i| {
            let (x, _) = sample(1000 + 7 * i);
            let (m, v) = gp.output(0).predict(&x);
            (m.to_bits(), v.to_bits())
        })
        .collect()
}

/// Steps until the first optimisation has finished and its swap is under way (or
/// done); returns the steps taken.
fn until_finished(gp: &mut Spgp) -> usize {
    let mut steps = 0;
    while gp.stats().outputs[0].learning_runs == 0 {
        gp.learn_step();
        steps += 1;
        assert!(steps < 1_000_000, "never finishes");
    }
    steps
}

#[test]
fn a_split_spgp_swap_is_the_whole_swap_and_absorbs_the_samples_of_meanwhile() {
    // Whole: the optimisation finishes and swaps in the same step.
    let mut whole = spgp(0);
    until_finished(&mut whole);
    assert_eq!(whole.stats().outputs[0].swaps, 1, "the test needs a swap");
    // Split, nothing learned meanwhile: the same posterior, bit for bit, over several
    // steps.
    let mut split = spgp(20_000);
    until_finished(&mut split);
    let mut steps = 0;
    while split.stats().outputs[0].swaps == 0 {
        split.learn_step();
        steps += 1;
        assert!(steps < 10_000);
    }
    assert!(steps >= 3, "{steps} steps: the swap was not split");
    assert_eq!(spgp_bits(&split), spgp_bits(&whole));
    // Split with a sample learned before every step of the swap: as the whole swap
    // followed by those samples.
    let mut reference = spgp(0);
    until_finished(&mut reference);
    let mut interleaved = spgp(20_000);
    until_finished(&mut interleaved);
    let mut next = 300;
    while interleaved.stats().outputs[0].swaps == 0 {
        let (x, y) = sample(next);
        interleaved.update(&x, &[y]).unwrap();
        reference.update(&x, &[y]).unwrap();
        next += 1;
        interleaved.learn_step();
    }
    assert!(next > 302);
    assert_eq!(spgp_bits(&interleaved), spgp_bits(&reference));
}
