//! The resumable NCG optimiser on functions with known minima.

use proptest::prelude::*;

use crate::ncg::{Ncg, NcgOptions, NcgStatus, Objective};

/// Counts evaluations so that tests can check "at most one per step".
struct Counted<F> {
    f: F,
    calls: usize,
}

impl<F: FnMut(&[f64], &mut [f64]) -> f64> Objective for Counted<F> {
    fn evaluate(&mut self, x: &[f64], g: &mut [f64]) -> f64 {
        self.calls += 1;
        (self.f)(x, g)
    }
}

#[test]
fn quadratic_reaches_the_exact_minimum() {
    // f = 1/2 x^T A x - b^T x, A SPD 4x4: minimum at A^{-1} b.
    let a = [
        [4.0, 1.0, 0.5, 0.0],
        [1.0, 3.0, 0.2, 0.1],
        [0.5, 0.2, 2.0, 0.3],
        [0.0, 0.1, 0.3, 1.0],
    ];
    let b = [1.0, -2.0, 0.5, 3.0];
    let mut obj = Counted {
        f: |x: &[f64], g: &mut [f64]| {
            let mut f = 0.0;
            for i in 0..4 {
                let ax: f64 = (0..4).map(|j| a[i][j] * x[j]).sum();
                g[i] = ax - b[i];
                f += 0.5 * x[i] * ax - b[i] * x[i];
            }
            f
        },
        calls: 0,
    };
    let mut ncg = Ncg::new(
        &[0.0; 4],
        NcgOptions {
            tolerance: 1e-10,
            ..NcgOptions::default()
        },
    );
    let mut max_per_step = 0;
    loop {
        let before = obj.calls;
        let s = ncg.step(&mut obj);
        max_per_step = max_per_step.max(obj.calls - before);
        if s != NcgStatus::Running {
            assert_eq!(s, NcgStatus::Converged);
            break;
        }
    }
    assert_eq!(max_per_step, 1, "every step does at most one evaluation");
    let mut g = [0.0; 4];
    (obj.f)(ncg.best(), &mut g);
    let gn: f64 = g.iter().map(|v| v * v).sum::<f64>().sqrt();
    assert!(gn < 1e-8, "gradient at the result {gn}");
    // Conjugate gradients on a quadratic with exact line searches: about n iterations.
    assert!(ncg.iterations() <= 8, "{} iterations", ncg.iterations());
}

#[test]
fn rosenbrock_reaches_one_one() {
    let rosen = |x: &[f64], g: &mut [f64]| {
        let (a, b) = (x[0], x[1]);
        g[0] = -2.0 * (1.0 - a) - 400.0 * a * (b - a * a);
        g[1] = 200.0 * (b - a * a);
        (1.0 - a).powi(2) + 100.0 * (b - a * a).powi(2)
    };
    let mut obj = Counted { f: rosen, calls: 0 };
    let mut ncg = Ncg::new(
        &[-1.2, 1.0],
        NcgOptions {
            max_iterations: 5000,
            tolerance: 1e-10,
            line_search_iterations: 10,
            line_search_tolerance: 1e-10,
            sigma0: 1e-4,
            ..NcgOptions::default()
        },
    );
    let mut steps = 0;
    while ncg.step(&mut obj) == NcgStatus::Running {
        steps += 1;
        assert!(steps < 100_000);
    }
    let x = ncg.best();
    assert!(
        (x[0] - 1.0).abs() < 1e-5 && (x[1] - 1.0).abs() < 1e-5,
        "{x:?}"
    );
    assert!(ncg.best_value() < 1e-10);
    assert!(ncg.best_value() <= ncg.initial_value());
    assert_eq!(obj.calls, ncg.evaluations());
}

#[test]
fn resumable_equals_uninterrupted() {
    // Interleaving other work between steps changes nothing: same result bit for bit,
    // and the state serialises mid-run.
    let f = |x: &[f64], g: &mut [f64]| {
        g[0] = 4.0 * (x[0] - 1.0).powi(3) + x[1];
        g[1] = 2.0 * (x[1] + 0.5) + x[0];
        (x[0] - 1.0).powi(4) + (x[1] + 0.5).powi(2) + x[0] * x[1]
    };
    let mut a = Ncg::new(&[3.0, 3.0], NcgOptions::default());
    let mut fa = f;
    let sa = a.minimise(&mut fa);
    let mut b = Ncg::new(&[3.0, 3.0], NcgOptions::default());
    let mut fb = f;
    for _ in 0..7 {
        b.step(&mut fb);
    }
    let json = serde_json::to_string(&b).unwrap();
    let mut b: Ncg = serde_json::from_str(&json).unwrap();
    let sb = b.minimise(&mut fb);
    assert_eq!(sa, sb);
    assert_eq!(a.best(), b.best());
}

#[test]
fn non_finite_regions_are_backed_off() {
    // A quadratic that is undefined for x > 2; the minimum (1.5) is just inside.
    let mut f = |x: &[f64], g: &mut [f64]| {
        if x[0] > 2.0 {
            return f64::NAN;
        }
        g[0] = 2.0 * (x[0] - 1.5);
        (x[0] - 1.5).powi(2)
    };
    let mut ncg = Ncg::new(
        &[-10.0],
        NcgOptions {
            sigma0: 1.0,
            ..NcgOptions::default()
        },
    );
    let s = ncg.minimise(&mut f);
    assert_ne!(s, NcgStatus::Failed);
    assert!((ncg.best()[0] - 1.5).abs() < 1e-6, "{:?}", ncg.best());
}

#[test]
fn failed_start_is_reported() {
    let mut f = |_: &[f64], _: &mut [f64]| f64::INFINITY;
    let mut ncg = Ncg::new(&[0.0], NcgOptions::default());
    assert_eq!(ncg.minimise(&mut f), NcgStatus::Failed);
    assert_eq!(ncg.best(), &[0.0]);
}

#[test]
fn ask_and_tell_is_step_by_step_the_same_optimisation() {
    // Rosenbrock, with a region where the objective cannot be evaluated (x0 > 1.6).
    let rosen = |x: &[f64], g: &mut [f64]| {
        if x[0] > 1.6 {
            return f64::NAN;
        }
        let (a, b) = (1.0 - x[0], x[1] - x[0] * x[0]);
        g[0] = -2.0 * a - 400.0 * x[0] * b;
        g[1] = 200.0 * b;
        a * a + 100.0 * b * b
    };
    let options = NcgOptions {
        max_iterations: 200,
        ..NcgOptions::default()
    };
    let mut stepped = Ncg::new(&[-1.2, 1.0], options.clone());
    let mut told = Ncg::new(&[-1.2, 1.0], options);
    let mut f = rosen;
    let mut g = [0.0; 2];
    loop {
        let s1 = stepped.step(&mut f);
        let Some(p) = told.ask() else {
            panic!("ask ended before step did");
        };
        let p = [p[0], p[1]];
        assert_eq!(
            told.ask().map(|q| [q[0], q[1]]),
            Some(p),
            "asking twice moves nothing"
        );
        let v = rosen(&p, &mut g);
        let s2 = told.tell(v, &g);
        assert_eq!(s1, s2);
        assert_eq!(stepped.x(), told.x());
        if s1 != NcgStatus::Running {
            break;
        }
    }
    assert!(told.ask().is_none());
    assert_eq!(told.tell(0.0, &g), stepped.status());
    assert_eq!(stepped.best(), told.best());
    assert_eq!(stepped.evaluations(), told.evaluations());
    assert!(stepped.best_value() < 1e-6, "{}", stepped.best_value());
}

proptest! {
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
