//! Criterion benches of the dynamics hot paths on the PUMA 560 (6 DOF, shipped DH
//! model with drives) and the synthetic 7-DOF URDF arm `models/arm7.urdf`.
//!
//! Run with
//! `cargo bench -p invdyn-dynamics --bench dynamics -- --warm-up-time 1 --measurement-time 3`.
//!
//! Each group measures one call of: `rne` (rigid-body RNE), `mass_matrix` (CRBA),
//! forward dynamics (`forward_dynamics_full` on the PUMA, `forward_dynamics` on arm7:
//! CRBA + bias RNE + Cholesky), `fk_jacobian` (tool pose and geometric Jacobian from one
//! kinematic pass), `inverse_dynamics` (RNE + armature + friction) and `coriolis_matrix`
//! (`2n + 1` RNE passes). Inputs are fixed pseudo-random states passed through
//! `black_box`; the workspace and outputs are preallocated, as in a control loop.

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use invdyn_dynamics::{
    Model, Workspace, coriolis_matrix, forward_dynamics, forward_dynamics_full,
    forward_kinematics_and_jacobian, inverse_dynamics, mass_matrix, rne, urdf,
};
use nalgebra::DMatrix;

/// The 7-DOF arm, embedded so the bench does not depend on the working directory.
const ARM7_URDF: &str = include_str!("../models/arm7.urdf");

/// A fixed "random-ish" state: `q` in +-1.5 rad, `qd` in +-2 rad/s, `qdd` in +-5 rad/s^2
/// (an LCG, so every run measures the same numbers).
fn state(n: usize, seed: u64) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
    let mut x = seed;
    let mut next = |scale: f64| {
        x = x
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        scale * (((x >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0)
    };
    let q = (0..n).map(|_| next(1.5)).collect();
    let qd = (0..n).map(|_| next(2.0)).collect();
    let qdd = (0..n).map(|_| next(5.0)).collect();
    (q, qd, qdd)
}

/// Which forward dynamics a group measures.
#[derive(Clone, Copy)]
enum Fd {
    /// `forward_dynamics` (rigid body).
    Rigid,
    /// `forward_dynamics_full` (armature and friction).
    Full,
}

fn bench_robot(c: &mut Criterion, group_name: &str, model: &Model, fd: Fd, seed: u64) {
    let n = model.dof();
    let mut ws = Workspace::new(model);
    let (q, qd, qdd) = state(n, seed);
    let mut tau = vec![0.0; n];
    let mut out = vec![0.0; n];
    let mut m = DMatrix::zeros(n, n);
    let mut jac = DMatrix::zeros(6, n);
    // Torques that the forward dynamics turns back into `qdd`.
    inverse_dynamics(model, &mut ws, &q, &qd, &qdd, &mut tau).expect("inverse dynamics");
    let tau_in = tau.clone();

    let mut g = c.benchmark_group(group_name);
    g.bench_function("rne", |b| {
        b.iter(|| {
            rne(
                model,
                &mut ws,
                black_box(&q),
                black_box(&qd),
                black_box(&qdd),
                &mut out,
            )
            .expect("rne");
            black_box(&out);
        })
    });
    g.bench_function("mass_matrix", |b| {
        b.iter(|| {
            mass_matrix(model, &mut ws, black_box(&q), &mut m).expect("mass matrix");
            black_box(&m);
        })
    });
    let fd_name = match fd {
        Fd::Rigid => "forward_dynamics",
        Fd::Full => "forward_dynamics_full",
    };
    g.bench_function(fd_name, |b| {
        b.iter(|| {
            let (q, qd, tau) = (black_box(&q), black_box(&qd), black_box(&tau_in));
            match fd {
                Fd::Rigid => forward_dynamics(model, &mut ws, q, qd, tau, &mut out),
                Fd::Full => forward_dynamics_full(model, &mut ws, q, qd, tau, &mut out),
            }
            .expect("forward dynamics");
            black_box(&out);
        })
    });
    g.bench_function("fk_jacobian", |b| {
        b.iter(|| {
            let pose = forward_kinematics_and_jacobian(model, &mut ws, black_box(&q), &mut jac)
                .expect("fk and jacobian");
            black_box((pose, &jac));
        })
    });
    g.bench_function("inverse_dynamics", |b| {
        b.iter(|| {
            inverse_dynamics(
                model,
                &mut ws,
                black_box(&q),
                black_box(&qd),
                black_box(&qdd),
                &mut out,
            )
            .expect("inverse dynamics");
            black_box(&out);
        })
    });
    g.bench_function("coriolis_matrix", |b| {
        b.iter(|| {
            coriolis_matrix(model, &mut ws, black_box(&q), black_box(&qd), &mut m)
                .expect("coriolis matrix");
            black_box(&m);
        })
    });
    g.finish();
}

fn puma560(c: &mut Criterion) {
    let model = Model::load("puma560").expect("shipped puma560");
    bench_robot(c, "puma560", &model, Fd::Full, 2012);
}

fn arm7(c: &mut Criterion) {
    let model = urdf::from_urdf_str(ARM7_URDF, Some("tool0")).expect("models/arm7.urdf");
    assert_eq!(model.dof(), 7);
    bench_robot(c, "arm7", &model, Fd::Rigid, 7);
}

criterion_group!(benches, puma560, arm7);
criterion_main!(benches);
