//! Property tests: the SOGP update algebra and robustness on arbitrary inputs, NCG on
//! random convex quadratics, and for all three learners: any sequence of finite updates
//! (huge and tiny magnitudes, duplicates, interleaved learning) leaves predictions
//! finite, refused updates leave the model bit-identical, and the model saves, loads
//! and continues bit-identically.

use invdyn_sogp::{
    GpConfig, GpError, Gpr, Hyperparameters, KernelKind, SogpSettings, SparseOnlineGp, Spgp,
    StepKind,
};
use proptest::prelude::*;

fn gp(capacity: usize, ls: f64, noise: f64) -> SparseOnlineGp {
    let hp = Hyperparameters::new(KernelKind::SeArd, 2, &[ls], 1.0, noise, 1e-6).unwrap();
    SparseOnlineGp::new(
        hp,
        SogpSettings {
            capacity,
            novelty: 1e-4,
            eta_scaling: true,
            rebuild_every: 50,
            jitter: 1e-8,
            window: 10,
        },
    )
}

fn points() -> impl Strategy<Value = Vec<(f64, f64, f64)>> {
    proptest::collection::vec((-3.0f64..3.0, -3.0f64..3.0, -2.0f64..2.0), 1..60)
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(48))]

    #[test]
    fn full_step_then_delete_equals_projected_step(
        history in points(),
        x in (-3.0f64..3.0, -3.0f64..3.0),
        y in -2.0f64..2.0,
    ) {
        let mut base = gp(30, 0.9, 0.05);
        for (a, b, t) in &history {
            base.update(&[*a, *b], *t);
        }
        let x = [x.0, x.1];
        let mut full = base.clone();
        prop_assume!(full.update_forced(&x, y, StepKind::Full) == StepKind::Full);
        full.delete(full.len() - 1);
        let mut proj = base.clone();
        proj.update_forced(&x, y, StepKind::Projected);
        let scale = |v: &[f64]| v.iter().fold(1.0f64, |m, a| m.max(a.abs()));
        let close = |a: &[f64], b: &[f64]| {
            a.iter().zip(b).all(|(p, q)| (p - q).abs() <= 1e-8 * scale(b))
        };
        prop_assert!(close(full.alpha(), proj.alpha()));
        prop_assert!(close(&full.c_matrix(), &proj.c_matrix()));
    }

    #[test]
    fn variances_are_finite_and_non_negative_for_any_input(
        samples in proptest::collection::vec((-5.0f64..5.0, -5.0f64..5.0, -1e3f64..1e3), 1..200),
        capacity in 1usize..12,
        ls in 0.05f64..5.0,
        noise in 1e-6f64..1.0,
    ) {
        let mut g = gp(capacity, ls, noise);
        for (a, b, t) in &samples {
            g.update(&[*a, *b], *t);
            let (m, v) = g.predict(&[*b, *a]);
            prop_assert!(m.is_finite() && v.is_finite() && v >= 0.0, "{m} {v}");
        }
        prop_assert!(g.len() <= capacity);
    }
}

/// A finite value: mostly moderate, else of any magnitude (normal, subnormal, zero,
/// powers of ten up to and beyond `MAX_MAGNITUDE`).
fn value() -> impl Strategy<Value = f64> {
    prop_oneof![
        6 => -3.0f64..3.0,
        1 => proptest::num::f64::NORMAL | proptest::num::f64::SUBNORMAL | proptest::num::f64::ZERO,
        2 => (-70i32..70, any::<bool>()).prop_map(|(e, neg)| if neg { -(10f64.powi(e)) } else { 10f64.powi(e) }),
    ]
}

/// One step: input, targets, whether to repeat the previous input, whether to learn.
fn steps() -> impl Strategy<Value = Vec<([f64; 2], [f64; 2], bool, bool)>> {
    proptest::collection::vec(
        (
            (value(), value()),
            (value(), value()),
            proptest::bool::weighted(0.2),
            any::<bool>(),
        )
            .prop_map(|((a, b), (c, d), dup, learn)| ([a, b], [c, d], dup, learn)),
        1..40,
    )
}

trait Learner: Sized + Clone {
    fn update(&mut self, x: &[f64], y: &[f64]) -> Result<(), GpError>;
    fn predict(&self, x: &[f64], m: &mut [f64], v: &mut [f64]) -> Result<(), GpError>;
    fn learn(&mut self);
    fn to_json(&self) -> Result<String, GpError>;
    fn from_json(s: &str) -> Result<Self, GpError>;
}

macro_rules! learner {
    ($t:ty, $learn:expr) => {
        impl Learner for $t {
            fn update(&mut self, x: &[f64], y: &[f64]) -> Result<(), GpError> {
                <$t>::update(self, x, y)
            }
            fn predict(&self, x: &[f64], m: &mut [f64], v: &mut [f64]) -> Result<(), GpError> {
                <$t>::predict(self, x, m, v)
            }
            fn learn(&mut self) {
                let f: fn(&mut $t) = $learn;
                f(self)
            }
            fn to_json(&self) -> Result<String, GpError> {
                <$t>::to_json(self)
            }
            fn from_json(s: &str) -> Result<Self, GpError> {
                <$t>::from_json(s)
            }
        }
    };
}
learner!(invdyn_sogp::Sogp, |m| {
    m.learn_step();
});
learner!(Spgp, |m| {
    m.learn_step();
});
learner!(Gpr, |_| {});

/// Runs `steps` through `m`, checking the properties; returns a failure message.
fn check<M: Learner>(mut m: M, steps: &[([f64; 2], [f64; 2], bool, bool)]) -> Result<(), String> {
    let (mut mean, mut var) = ([0.0; 2], [0.0; 2]);
    let mut prev = [0.0, 0.0];
    for (i, (x, y, dup, learn)) in steps.iter().enumerate() {
        let x = if *dup { prev } else { *x };
        prev = x;
        let before = m.to_json().map_err(|e| format!("step {i}: to_json: {e}"))?;
        if let Err(e) = m.update(&x, y) {
            if e.refusal_reason().is_none() {
                return Err(format!("step {i}: {x:?} {y:?}: not a refusal: {e}"));
            }
            if m.to_json().unwrap() != before {
                return Err(format!("step {i}: refused ({e}) but the model changed"));
            }
        }
        if *learn {
            m.learn();
        }
        for p in [x, [0.5, -0.5]] {
            if p.iter().all(|v| v.abs() <= 1e60) {
                m.predict(&p, &mut mean, &mut var)
                    .map_err(|e| format!("step {i}: predict {p:?}: {e}"))?;
                if !mean.iter().chain(&var).all(|v| v.is_finite()) {
                    return Err(format!("step {i}: predict {p:?}: {mean:?} {var:?}"));
                }
            }
        }
    }
    let json = m.to_json().map_err(|e| format!("to_json: {e}"))?;
    let mut loaded = M::from_json(&json).map_err(|e| format!("from_json: {e}"))?;
    let (mut m2, mut v2) = ([0.0; 2], [0.0; 2]);
    m.predict(&[0.1, 0.2], &mut mean, &mut var).unwrap();
    loaded.predict(&[0.1, 0.2], &mut m2, &mut v2).unwrap();
    if (mean, var) != (m2, v2) {
        return Err("the loaded model predicts differently".into());
    }
    let r1 = m.update(&[0.3, 0.1], &[1.0, -1.0]).is_ok();
    let r2 = loaded.update(&[0.3, 0.1], &[1.0, -1.0]).is_ok();
    if r1 != r2 || m.to_json().unwrap() != loaded.to_json().unwrap() {
        return Err("the loaded model continues differently".into());
    }
    Ok(())
}

fn cfg(capacity: usize) -> GpConfig {
    GpConfig {
        capacity: Some(capacity),
        window: Some(10),
        max_iterations: 4,
        rebuild_every: 7,
        ..GpConfig::default()
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(40))]

    #[test]
    fn any_finite_updates_leave_a_sogp_finite_and_savable(s in steps()) {
        let m = invdyn_sogp::Sogp::new(cfg(5), 2, 2).unwrap();
        prop_assert_eq!(check(m, &s), Ok(()));
    }

    #[test]
    fn any_finite_updates_leave_an_spgp_finite_and_savable(s in steps()) {
        let m = Spgp::new(cfg(4), 2, 2).unwrap();
        prop_assert_eq!(check(m, &s), Ok(()));
    }

    #[test]
    fn any_finite_updates_leave_an_exact_gp_finite_and_savable(s in steps()) {
        let m = Gpr::new(cfg(25), 2, 2).unwrap();
        prop_assert_eq!(check(m, &s), Ok(()));
    }
}
