#![allow(clippy::needless_range_loop)]
//! The plant: energy conservation, an analytic pendulum, friction at zero velocity,
//! voltage drive, payloads, determinism and bad input.

use invdyn_dynamics::*;
use invdyn_sim::*;
use nalgebra::{Isometry3, Vector3};

fn pendulum(length: f64, mass: f64) -> Model {
    // One revolute joint about the world y axis (DH alpha = pi/2 turns z_0 = x... use a
    // base rotation instead): base rotated so the joint axis is horizontal.
    DhRobot {
        name: "pendulum".into(),
        gravity: Vector3::new(0.0, 0.0, -9.81),
        base: Isometry3::rotation(Vector3::x() * std::f64::consts::FRAC_PI_2),
        tool: Isometry3::identity(),
        links: vec![DhLink {
            name: "j".into(),
            kind: JointKind::Revolute,
            a: length,
            alpha: 0.0,
            d: 0.0,
            offset: 0.0,
            inertial: Inertial::point_mass(mass, Vector3::zeros()),
            limits: None,
            velocity_limit: None,
            drive: Drive::default(),
            motor: None,
        }],
        poses: Default::default(),
    }
    .build()
    .unwrap()
}

/// Complete elliptic integral of the first kind K(k) by the arithmetic-geometric mean.
fn ellip_k(k: f64) -> f64 {
    let (mut a, mut b) = (1.0f64, (1.0 - k * k).sqrt());
    for _ in 0..40 {
        let (an, bn) = (0.5 * (a + b), (a * b).sqrt());
        a = an;
        b = bn;
    }
    std::f64::consts::PI / (2.0 * a)
}

#[test]
fn pendulum_period_matches_the_elliptic_solution() {
    let (l, m, g) = (0.8, 1.5, 9.81);
    let model = pendulum(l, m);
    // q = 0 puts the mass at +x (horizontal); the hanging equilibrium is q = -pi/2.
    let theta0 = 2.0f64; // rad from the bottom: a large, strongly nonlinear swing
    let mut plant = Plant::new(model, PlantConfig::default()).unwrap();
    let q_bottom = -std::f64::consts::FRAC_PI_2;
    plant.reset(&[q_bottom + theta0], &[0.0]).unwrap();
    let expected = 4.0 * (l / g).sqrt() * ellip_k((theta0 / 2.0).sin());
    // Time the upward zero crossings of the angle from the bottom (linear interpolation).
    let mut crossings = Vec::new();
    let mut prev = theta0;
    while crossings.len() < 4 {
        plant.step(&[0.0]).unwrap();
        let th = plant.q()[0] - q_bottom;
        if prev < 0.0 && th >= 0.0 {
            let frac = -prev / (th - prev);
            crossings.push(plant.time() - 1e-3 * (1.0 - frac));
        }
        prev = th;
        assert!(plant.time() < 60.0);
    }
    let period = (crossings[3] - crossings[0]) / 3.0;
    eprintln!(
        "pendulum period {period} s, elliptic {expected} s, rel. error {:e}",
        (period - expected).abs() / expected
    );
    assert!(
        (period - expected).abs() < 1e-9 * expected,
        "period {period} vs elliptic {expected}"
    );
    // Amplitude is conserved (no friction): the swing still reaches theta0.
    let mut max = 0.0f64;
    for _ in 0..(expected / 1e-3) as usize {
        plant.step(&[0.0]).unwrap();
        max = max.max(plant.q()[0] - q_bottom);
    }
    assert!((max - theta0).abs() < 1e-5, "amplitude {max} vs {theta0}");
}

fn energy_drift(integrator: Integrator, seconds: f64) -> f64 {
    let model = Model::load("puma560").unwrap().without_friction();
    let config = PlantConfig {
        integrator,
        coulomb: CoulombModel::Off,
        ..PlantConfig::default()
    };
    let mut plant = Plant::new(model, config).unwrap();
    plant
        .reset(
            &[0.3, -0.2, 0.4, 0.5, -0.6, 0.2],
            &[0.5, -0.4, 0.8, 1.0, -1.0, 0.7],
        )
        .unwrap();
    let e0 = plant.energy().unwrap();
    let mut worst = 0.0f64;
    let zero = [0.0; 6];
    for _ in 0..(seconds / 1e-3).round() as usize {
        plant.step(&zero).unwrap();
        worst = worst.max((plant.energy().unwrap() - e0).abs());
    }
    worst / e0.abs()
}

#[test]
fn rk4_conserves_energy_of_the_unforced_puma() {
    let drift = energy_drift(Integrator::Rk4, 10.0);
    eprintln!("RK4 1 ms, 10 s: max relative energy error {drift:e}");
    assert!(
        drift < 1e-6,
        "RK4 relative energy drift {drift:e} over 10 s"
    );
}

#[test]
fn semi_implicit_euler_energy_error_is_bounded() {
    // Documented bound for the first-order scheme at 1 ms: below 0.5 % over 10 s
    // (measured 1.4e-3).
    let drift = energy_drift(Integrator::SemiImplicitEuler, 10.0);
    eprintln!("semi-implicit Euler 1 ms, 10 s: max relative energy error {drift:e}");
    assert!(
        drift < 5e-3,
        "semi-implicit Euler relative energy error {drift:e}"
    );
    assert!(
        drift > 1e-6,
        "a first-order scheme cannot be this exact: {drift:e}"
    );
}

#[test]
fn coulomb_friction_sticks_and_settles_without_chatter() {
    // One joint, horizontal axis removed from gravity: gravity along the axis.
    let mut spec = pendulum(0.5, 2.0).into_spec();
    spec.gravity = Vector3::zeros();
    spec.joints[0].drive = Drive {
        gear_ratio: 50.0,
        motor_inertia: 1e-4,
        viscous: 0.0,
        coulomb: [0.02, -0.02],
    };
    let model = Model::from_spec(spec).unwrap();
    let tc = 50.0 * 0.02; // joint-side Coulomb level, 1 N m
    let mut plant = Plant::new(model, PlantConfig::default()).unwrap();
    // (a) At rest under 30 % of the Coulomb level: it creeps at most eps atanh(0.3).
    plant.reset(&[0.0], &[0.0]).unwrap();
    for _ in 0..2000 {
        plant.step(&[0.3 * tc]).unwrap();
    }
    let creep = 0.01 * 0.3f64.atanh();
    assert!(
        plant.qd()[0] > 0.0 && plant.qd()[0] <= creep * 1.0001,
        "creep {}",
        plant.qd()[0]
    );
    // (b) Released with a velocity and no torque: decelerates to rest without the
    // velocity changing sign (no chatter, no oscillation growth).
    plant.reset(&[0.0], &[2.0]).unwrap();
    let mut sign_changes = 0;
    let mut prev = 2.0;
    for _ in 0..5000 {
        plant.step(&[0.0]).unwrap();
        let v = plant.qd()[0];
        if v * prev < 0.0 {
            sign_changes += 1;
        }
        assert!(v.abs() <= prev.abs() + 1e-15, "speed grew: {prev} -> {v}");
        prev = v;
    }
    assert_eq!(sign_changes, 0);
    assert!(
        plant.qd()[0].abs() < 1e-3,
        "did not settle: {}",
        plant.qd()[0]
    );
    // (c) Above the Coulomb level it accelerates at (tau - tc) / I.
    plant.reset(&[0.0], &[0.5]).unwrap();
    plant.step(&[3.0 * tc]).unwrap();
    let inertia = 2.0 * 0.25 + 50.0f64 * 50.0 * 1e-4;
    assert!((plant.qdd()[0] - 2.0 * tc / inertia).abs() < 1e-6 * (2.0 * tc / inertia));
}

#[test]
fn voltage_drive_matches_the_motor_model() {
    let crs = Model::load("crs_a460").unwrap();
    let config = PlantConfig {
        actuation: Actuation::Voltage,
        coulomb: CoulombModel::Off,
        ..PlantConfig::default()
    };
    let mut plant = Plant::new(crs.without_coulomb(), config.clone()).unwrap();
    let q = [0.1, 0.3, 0.5, 0.0, -0.4, 0.2];
    let qd = [0.2, -0.1, 0.3, 0.5, 0.1, -0.2];
    plant.reset(&q, &qd).unwrap();
    // Voltages for a chosen acceleration (inverse of 2.29); the plant reproduces it.
    let qdd = [1.0, -0.5, 2.0, 0.3, -1.0, 0.4];
    let mut ws = Workspace::new(&crs);
    let mut v = [0.0; 6];
    motor_voltages(&crs.without_coulomb(), &mut ws, &q, &qd, &qdd, &mut v).unwrap();
    plant.step(&v).unwrap();
    for i in 0..6 {
        assert!(
            (plant.qdd()[i] - qdd[i]).abs() < 1e-9,
            "joint {i}: {} vs {}",
            plant.qdd()[i],
            qdd[i]
        );
    }
    // Saturation at v_max.
    plant.step(&[100.0, -100.0, 0.0, 0.0, 0.0, 0.0]).unwrap();
    assert_eq!(&plant.applied()[..2], &[30.0, -30.0]);
    // The Puma has no motor constants: voltage input is refused with a clear error.
    let e = Plant::new(Model::load("puma560").unwrap(), config).unwrap_err();
    assert!(e.to_string().contains("DC-motor"), "{e}");
}

#[test]
fn payload_attach_detach_and_determinism() {
    let model = Model::load("puma560").unwrap();
    let mut a = Plant::new(model.clone(), PlantConfig::default()).unwrap();
    let mut b = Plant::new(model.clone(), PlantConfig::default()).unwrap();
    let q0 = [0.0, 0.8, -1.5, 0.0, 0.5, 0.0];
    for p in [&mut a, &mut b] {
        p.reset(&q0, &[0.0; 6]).unwrap();
    }
    let tau = [0.0, 20.0, 5.0, 0.0, 0.0, 0.0];
    for _ in 0..300 {
        a.step(&tau).unwrap();
        b.step(&tau).unwrap();
    }
    assert_eq!(a.q(), b.q(), "same inputs give bit-identical states");
    // A payload makes the arm sag faster under the same torques; detaching restores it.
    let mut loaded = Plant::new(model.clone(), PlantConfig::default()).unwrap();
    loaded.reset(&q0, &[0.0; 6]).unwrap();
    loaded
        .attach_payload(&Inertial::point_mass(5.0, Vector3::zeros()))
        .unwrap();
    let mut free = Plant::new(model, PlantConfig::default()).unwrap();
    free.reset(&q0, &[0.0; 6]).unwrap();
    for _ in 0..200 {
        loaded.step(&tau).unwrap();
        free.step(&tau).unwrap();
    }
    assert!(
        loaded.q()[1] < free.q()[1] - 1e-3,
        "payload {} vs free {}",
        loaded.q()[1],
        free.q()[1]
    );
    loaded.detach_payload();
    assert_eq!(loaded.model().joints()[5].inertial.mass, 0.09);
}

#[test]
fn bad_input_is_an_error() {
    let model = Model::load("puma560").unwrap();
    let bad = |c: PlantConfig, needle: &str| {
        let e = Plant::new(model.clone(), c).unwrap_err().to_string();
        assert!(e.contains(needle), "`{e}` lacks `{needle}`");
    };
    bad(
        PlantConfig {
            dt: 0.0,
            ..Default::default()
        },
        "dt",
    );
    bad(
        PlantConfig {
            dt: f64::NAN,
            ..Default::default()
        },
        "dt",
    );
    bad(
        PlantConfig {
            substeps: 0,
            ..Default::default()
        },
        "substeps",
    );
    bad(
        PlantConfig {
            torque_limits: Some(vec![1.0; 5]),
            ..Default::default()
        },
        "limits",
    );
    bad(
        PlantConfig {
            coulomb: CoulombModel::Smooth {
                velocity_scale: -1.0,
            },
            ..Default::default()
        },
        "velocity_scale",
    );
    let mut p = Plant::new(model, PlantConfig::default()).unwrap();
    assert!(
        p.step(&[0.0; 5])
            .unwrap_err()
            .to_string()
            .contains("command")
    );
    assert!(
        p.step(&[f64::NAN; 6])
            .unwrap_err()
            .to_string()
            .contains("command[0]")
    );
    assert!(p.reset(&[0.0; 6], &[f64::INFINITY; 6]).is_err());
    // A huge torque saturates at the limits when limits are set, and the state stays finite.
    let mut lim = Plant::new(
        Model::load("puma560").unwrap(),
        PlantConfig {
            torque_limits: Some(vec![50.0; 6]),
            ..Default::default()
        },
    )
    .unwrap();
    lim.step(&[1e9; 6]).unwrap();
    assert_eq!(lim.applied(), &[50.0; 6]);
}
