//! The trust region of online hyperparameter learning (`GpConfig::hyper_trust`): on a
//! densely sampled, noise-free smooth trajectory, the case of a control loop, maximum
//! likelihood on the BVs and window drives the noise towards its floor; with a trust
//! region every log-hyperparameter the model uses stays within `r` of its start.

use invdyn_sogp::{GpConfig, GpError, Sogp};

/// Inputs along a smooth 3-D trajectory at time `t`, and a noise-free target.
fn sample(t: f64) -> ([f64; 3], f64) {
    let x = [
        (0.7 * t).sin(),
        0.7 * (0.7 * t).cos(),
        (1.3 * t + 0.4).sin(),
    ];
    let y = 2.0 * x[0] + x[1] * x[2] + 0.5 * (2.0 * x[2]).cos();
    (x, y)
}

fn config(trust: Option<f64>) -> GpConfig {
    GpConfig {
        capacity: Some(15),
        window: Some(40),
        max_iterations: 20,
        learn_every: 1,
        hyper_trust: trust,
        ..GpConfig::default()
    }
}

/// Streams `n` samples 10 ms apart, one learning step per sample; returns the model
/// and the largest distance of any log-hyperparameter in use from the learner's
/// anchor once learning has swapped hyperparameters in (before, the model predicts
/// with the fixed defaults that the data-driven start, the anchor, replaces).
fn stream(trust: Option<f64>, n: usize) -> (Sogp, f64) {
    let mut gp = Sogp::new(config(trust), 3, 1).unwrap();
    let mut worst: f64 = 0.0;
    let mut p = Vec::new();
    for k in 0..n {
        let (x, y) = sample(k as f64 * 0.01);
        gp.update(&x, &[y]).unwrap();
        gp.learn_step();
        if gp.learner(0).unwrap().swaps() == 0 {
            continue;
        }
        let hp = gp.output(0).hyperparameters();
        p.resize(hp.n_params(), 0.0);
        hp.to_params(&mut p);
        let anchor = gp.learner(0).unwrap().anchor();
        for (a, b) in p.iter().zip(anchor) {
            worst = worst.max((a - b).abs());
        }
    }
    (gp, worst)
}

#[test]
fn learned_hyperparameters_stay_within_the_trust_region_which_binds_here() {
    let (free, free_worst) = stream(None, 3000);
    let (held, held_worst) = stream(Some(1.0), 3000);
    assert!(
        free.learner(0).unwrap().swaps() >= 2 && held.learner(0).unwrap().swaps() >= 2,
        "both learn: {} and {} swaps",
        free.learner(0).unwrap().swaps(),
        held.learner(0).unwrap().swaps()
    );
    // Without the region the noise falls far (the region would bind) ...
    assert!(
        free_worst > 2.0,
        "unconstrained learning moved at most {free_worst}"
    );
    // ... with it, nothing leaves it.
    assert!(held_worst <= 1.0 + 1e-12, "moved {held_worst} > 1");
    let noise = |g: &Sogp| g.output(0).hyperparameters().noise_variance();
    assert!(
        noise(&held) > noise(&free),
        "the region keeps the noise up: {} vs {}",
        noise(&held),
        noise(&free)
    );
    // The trust region survives saving and loading.
    let back = Sogp::from_json(&held.to_json().unwrap()).unwrap();
    assert_eq!(back.learner(0).unwrap().trust(), Some(1.0));
    assert_eq!(
        back.learner(0).unwrap().anchor(),
        held.learner(0).unwrap().anchor()
    );
}

#[test]
fn the_region_is_centred_on_the_hyperparameters_a_batch_initialisation_found() {
    let n = 400;
    let x = nalgebra::DMatrix::from_fn(n, 3, |r, c| sample(r as f64 * 0.05).0[c]);
    let y = nalgebra::DMatrix::from_fn(n, 1, |r, _| sample(r as f64 * 0.05).1);
    let mut gp = Sogp::new(config(Some(0.5)), 3, 1).unwrap();
    gp.initialise_hyperparameters(&x, &y).unwrap();
    let hp = gp.output(0).hyperparameters();
    let mut p = vec![0.0; hp.n_params()];
    hp.to_params(&mut p);
    // The region is centred when online learning starts, on the batch optimum.
    for k in 0..20 {
        let (x, y) = sample(k as f64 * 0.01);
        gp.update(&x, &[y]).unwrap();
        gp.learn_step();
    }
    assert!(gp.learner(0).unwrap().is_running());
    assert_eq!(gp.learner(0).unwrap().anchor(), &p[..]);
}

#[test]
fn a_trust_region_out_of_range_is_refused_naming_the_key() {
    for bad in [0.0, -1.0, f64::NAN, f64::INFINITY, 30.5] {
        match Sogp::new(config(Some(bad)), 3, 1) {
            Err(GpError::InvalidConfig { field, .. }) => assert_eq!(field, "hyper_trust"),
            other => panic!("hyper_trust = {bad}: {other:?}"),
        }
    }
    let cfg = GpConfig::from_toml_str("hyper_trust = 2.0").unwrap();
    assert_eq!(cfg.hyper_trust, Some(2.0));
    assert!(Sogp::new(cfg, 3, 1).is_ok());
}

#[test]
fn spgp_online_learning_stays_within_the_region_and_its_batch_fit_does_not_use_it() {
    use invdyn_sogp::Spgp;
    let cfg = |trust| GpConfig {
        capacity: Some(8),
        window: Some(60),
        max_iterations: 10,
        hyper_trust: trust,
        ..GpConfig::default()
    };
    let run = |trust: Option<f64>| {
        let mut gp = Spgp::new(cfg(trust), 3, 1).unwrap();
        let mut worst: f64 = 0.0;
        let mut p = Vec::new();
        for k in 0..3000 {
            let (x, y) = sample(k as f64 * 0.01);
            gp.update(&x, &[y]).unwrap();
            gp.learn_step();
            let out = gp.output(0);
            let Some(anchor) = out.anchor() else { continue };
            let hp = out.hyperparameters();
            p.resize(hp.n_params(), 0.0);
            hp.to_params(&mut p);
            for (a, b) in p.iter().zip(anchor) {
                worst = worst.max((a - b).abs());
            }
        }
        (gp, worst)
    };
    let (free, free_worst) = run(None);
    let (held, held_worst) = run(Some(0.5));
    assert!(
        free.output(0).learning_runs().1 >= 2 && held.output(0).learning_runs().1 >= 1,
        "both swap: {:?} and {:?}",
        free.output(0).learning_runs(),
        held.output(0).learning_runs()
    );
    assert!(
        free_worst > 0.5,
        "unconstrained: moved at most {free_worst}"
    );
    assert!(held_worst <= 0.5 + 1e-12, "moved {held_worst} > 0.5");
    // A batch fit is not confined: the same fit with and without the setting.
    let n = 300;
    let x = nalgebra::DMatrix::from_fn(n, 3, |r, c| sample(r as f64 * 0.05).0[c]);
    let y = nalgebra::DMatrix::from_fn(n, 1, |r, _| sample(r as f64 * 0.05).1);
    let fit = |trust| {
        let mut gp = Spgp::new(cfg(trust), 3, 1).unwrap();
        gp.fit(&x, &y).unwrap();
        gp.output(0).hyperparameters().clone()
    };
    assert_eq!(fit(None), fit(Some(0.01)));
}
