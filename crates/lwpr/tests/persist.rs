//! Persistence and configuration files: a saved and loaded model predicts identically
//! and continues learning bit-identically; malformed files are rejected; the TOML
//! configuration uses the reference library's parameter names.

mod common;

use common::{Rng, cross};
use invdyn_lwpr::{Kernel, Lwpr, LwprConfig, LwprError, MatrixSpec, NormSpec, PoolFullPolicy};

/// Two outputs (cross and a second smooth function) so that both pools are exercised.
fn sample(rng: &mut Rng) -> ([f64; 2], [f64; 2]) {
    let x = [rng.range(-1.0, 1.0), rng.range(-1.0, 1.0)];
    let y = [
        cross(x[0], x[1]) + 0.1 * rng.normal(),
        (2.0 * x[0]).sin() * x[1],
    ];
    (x, y)
}

fn check_bit_identical_continuation(config: LwprConfig) {
    let mut a = Lwpr::new(config, 2, 2).unwrap();
    let mut rng = Rng::new(21);
    for _ in 0..1500 {
        let (x, y) = sample(&mut rng);
        a.update(&x, &y).unwrap();
    }
    let text = a.to_json().unwrap();
    let mut b = Lwpr::from_json(&text).unwrap();
    assert_eq!(b.to_json().unwrap(), text);
    assert_eq!(a.stats(), b.stats());
    let (mut ya, mut yb) = ([0.0; 2], [0.0; 2]);
    let (mut ca, mut cb, mut wa, mut wb) = ([0.0; 2], [0.0; 2], [0.0; 2], [0.0; 2]);
    let (mut ja, mut jb) = ([0.0; 4], [0.0; 4]);
    let mut probe = Rng::new(5);
    for _ in 0..200 {
        let x = [probe.range(-1.2, 1.2), probe.range(-1.2, 1.2)];
        a.predict_with_confidence(&x, &mut ya, &mut ca, &mut wa)
            .unwrap();
        b.predict_with_confidence(&x, &mut yb, &mut cb, &mut wb)
            .unwrap();
        assert_eq!((ya, ca, wa), (yb, cb, wb));
        a.predict_jacobian(&x, &mut ya, &mut ja).unwrap();
        b.predict_jacobian(&x, &mut yb, &mut jb).unwrap();
        assert_eq!((ya, ja), (yb, jb));
    }
    for _ in 0..1500 {
        let (x, y) = sample(&mut rng);
        let pa = a.update(&x, &y).unwrap().to_vec();
        let pb = b.update(&x, &y).unwrap().to_vec();
        assert_eq!(pa, pb);
    }
    assert_eq!(a.to_json().unwrap(), b.to_json().unwrap());
}

#[test]
fn a_loaded_model_continues_bit_identically() {
    let tuned = LwprConfig {
        init_d: MatrixSpec::Scalar(50.0),
        init_alpha: MatrixSpec::Scalar(250.0),
        w_gen: 0.2,
        ..LwprConfig::default()
    };
    check_bit_identical_continuation(tuned.clone());
    check_bit_identical_continuation(LwprConfig {
        diag_only: false,
        meta: true,
        w_prune: 0.5,
        kernel: Kernel::Bisquare,
        norm_in: NormSpec::List(vec![0.7, 1.3]),
        norm_out: NormSpec::List(vec![2.0, 0.5]),
        ..tuned.clone()
    });
    check_bit_identical_continuation(LwprConfig {
        max_rfs: 15,
        pool_full: PoolFullPolicy::ReplaceWeakest,
        ..tuned
    });
}

#[test]
fn save_and_load_through_a_file() {
    let mut model = Lwpr::new(LwprConfig::default(), 2, 2).unwrap();
    let mut rng = Rng::new(3);
    for _ in 0..400 {
        let (x, y) = sample(&mut rng);
        model.update(&x, &y).unwrap();
    }
    let path = std::env::temp_dir().join(format!("invdyn-lwpr-test-{}.json", std::process::id()));
    model.save(&path).unwrap();
    let loaded = Lwpr::load(&path).unwrap();
    std::fs::remove_file(&path).unwrap();
    assert_eq!(loaded.to_json().unwrap(), model.to_json().unwrap());
    assert_eq!(loaded.n_data(), 400);
    assert!(Lwpr::load(std::env::temp_dir().join("invdyn-lwpr-no-such-file.json")).is_err());
    // serde works with any format through the Serialize / Deserialize impls
    let value = serde_json::to_value(&model).unwrap();
    let back: Lwpr = serde_json::from_value(value).unwrap();
    assert_eq!(back.to_json().unwrap(), model.to_json().unwrap());
}

#[test]
fn malformed_model_files_are_rejected() {
    let mut model = Lwpr::new(LwprConfig::default(), 2, 1).unwrap();
    model.update(&[0.1, 0.2], &[0.3]).unwrap();
    model.update(&[0.15, 0.2], &[0.3]).unwrap();
    let good = model.to_json().unwrap();
    assert!(Lwpr::from_json(&good).is_ok());
    let cases = [
        good.replace("invdyn-lwpr/1", "invdyn-lwpr/9"),
        good.replace("\"n_rfs\":1", "\"n_rfs\":2"),
        good.replace("\"beta0\":[", "\"beta0\":[1.0,"),
        good.replace("\"SSp\":", "\"SSq\":"),
        good.replace("\"w_gen\":0.1", "\"w_gen\":7.0"),
        good.replace("\"n_projections\":[2]", "\"n_projections\":[9]"),
        "{}".to_string(),
        "not json".to_string(),
    ];
    for (i, text) in cases.iter().enumerate() {
        assert_ne!(text, &good, "case {i} did not change the file");
        assert!(Lwpr::from_json(text).is_err(), "case {i} was accepted");
    }
}

#[test]
fn toml_configuration_uses_the_reference_names() {
    let text = r#"
        init_D = [[40, 2], [2, 30]]
        init_alpha = 250
        w_gen = 0.2
        w_prune = 0.9
        penalty = 1e-5
        diag_only = false
        meta = true
        meta_rate = 100
        update_D = true
        init_lambda = 0.995
        final_lambda = 0.9999
        tau_lambda = 0.999
        init_S2 = 1e-8
        add_threshold = 0.4
        kernel = "bisquare"
        norm_in = "std"
        norm_out = [2.0]
        cutoff = 0.01
        max_rfs = 200
        max_projections = 2
        pool_full = "replace_weakest"
        prior_weight = 10
        prior_tol = 1e-6
    "#;
    let mut config = LwprConfig::from_toml_str(text).unwrap();
    assert_eq!(
        config.init_d,
        MatrixSpec::Full(vec![vec![40.0, 2.0], vec![2.0, 30.0]])
    );
    assert_eq!(config.init_alpha, MatrixSpec::Scalar(250.0));
    assert_eq!(config.kernel, Kernel::Bisquare);
    assert_eq!(config.pool_full, PoolFullPolicy::ReplaceWeakest);
    assert_eq!((config.max_rfs, config.max_projections), (200, Some(2)));
    assert_eq!(config.prior_weight, Some(10.0));
    assert!(!config.diag_only && config.meta && config.update_d);
    assert!(config.needs_std());
    assert!(
        Lwpr::new(config.clone(), 2, 1).is_err(),
        "\"std\" must be resolved first"
    );
    config.resolve_std(&[0.5, 0.0], &[3.0]);
    assert_eq!(config.norm_in, NormSpec::List(vec![0.5, 1.0]));
    assert_eq!(
        config.norm_out,
        NormSpec::List(vec![2.0]),
        "numbers are kept"
    );
    assert!(!config.needs_std());
    let model = Lwpr::new(config.clone(), 2, 1).unwrap();
    assert_eq!(model.stats().max_projections, 2);

    // a number and a list for init_D; the reference's capitalised kernel name
    let c = LwprConfig::from_toml_str("init_D = 50\nkernel = \"Gaussian\"").unwrap();
    assert_eq!(c.init_d, MatrixSpec::Scalar(50.0));
    assert_eq!(
        c.w_gen,
        LwprConfig::default().w_gen,
        "missing keys take the defaults"
    );
    let c = LwprConfig::from_toml_str("init_D = [10, 20.5]\nnorm_in = 2").unwrap();
    assert_eq!(c.init_d, MatrixSpec::Diagonal(vec![10.0, 20.5]));
    assert_eq!(c.norm_in, NormSpec::Value(2.0));
    assert!(Lwpr::new(c, 2, 1).is_ok());

    // typos and bad values are errors
    assert!(matches!(
        LwprConfig::from_toml_str("w_gne = 0.2"),
        Err(LwprError::Toml(_))
    ));
    assert!(LwprConfig::from_toml_str("kernel = \"triangle\"").is_err());
    assert!(LwprConfig::from_toml_str("norm_in = \"mean\"").is_err());

    // the configuration round-trips through TOML and JSON
    let back = LwprConfig::from_toml_str(&toml::to_string(&config).unwrap()).unwrap();
    assert_eq!(back, config);
    let json = serde_json::to_string(&LwprConfig::default()).unwrap();
    assert!(
        json.contains("\"init_D\":25.0") && json.contains("\"update_D\":true"),
        "{json}"
    );
    let back: LwprConfig = serde_json::from_str(&json).unwrap();
    assert_eq!(back, LwprConfig::default());
}

#[test]
fn defaults_are_the_reference_defaults() {
    let c = LwprConfig::default();
    assert_eq!(c.init_d, MatrixSpec::Scalar(25.0));
    assert_eq!(c.init_alpha, MatrixSpec::Scalar(50.0));
    assert_eq!((c.w_gen, c.w_prune, c.penalty), (0.1, 1.0, 1e-6));
    assert_eq!(
        (c.init_lambda, c.final_lambda, c.tau_lambda),
        (0.999, 0.99999, 0.9999)
    );
    assert_eq!(
        (c.init_s2, c.add_threshold, c.meta_rate),
        (1e-10, 0.5, 250.0)
    );
    assert!(c.diag_only && !c.meta && c.update_d);
    assert_eq!(c.kernel, Kernel::Gaussian);
    assert_eq!(
        (c.norm_in, c.norm_out),
        (NormSpec::Value(1.0), NormSpec::Value(1.0))
    );
}
