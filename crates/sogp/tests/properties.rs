//! Property tests: the SOGP update algebra and robustness on arbitrary inputs, and NCG
//! on random convex quadratics.

use invdyn_sogp::{
    Hyperparameters, KernelKind, Ncg, NcgOptions, NcgStatus, SogpSettings, SparseOnlineGp, StepKind,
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

    #[test]
    fn ncg_minimises_random_convex_quadratics(
        diag in proptest::collection::vec(0.1f64..10.0, 1..8),
        seed in 0u64..1000,
    ) {
        let n = diag.len();
        let b: Vec<f64> = (0..n).map(|i| ((seed + i as u64) % 7) as f64 - 3.0).collect();
        let mut f = |x: &[f64], g: &mut [f64]| {
            let mut v = 0.0;
            for i in 0..n {
                g[i] = diag[i] * x[i] - b[i];
                v += 0.5 * diag[i] * x[i] * x[i] - b[i] * x[i];
            }
            v
        };
        let mut ncg = Ncg::new(&vec![0.0; n], NcgOptions { tolerance: 1e-10, ..NcgOptions::default() });
        prop_assert_eq!(ncg.minimise(&mut f), NcgStatus::Converged);
        for i in 0..n {
            prop_assert!((ncg.best()[i] - b[i] / diag[i]).abs() < 1e-7);
        }
    }
}
