//! Issue 14: the simulator validates its whole configuration against documented limits
//! (`invdyn_sim::limits`), checks sizes before allocating, and never leaves a plant
//! with a non-finite state.

use invdyn_dynamics::Model;
use invdyn_sim::limits::{MAX_COUNTS_PER_REV, MAX_DT, MAX_PE_TERMS, MAX_SUBSTEPS, MIN_DT};
use invdyn_sim::trajectory::*;
use invdyn_sim::*;

fn puma() -> Model {
    Model::load("puma560").unwrap()
}

fn assert_mentions(e: &str, needles: &[&str]) {
    for n in needles {
        assert!(e.contains(n), "error `{e}` does not mention `{n}`");
    }
}

fn plant_err(c: PlantConfig) -> String {
    Plant::new(puma(), c).unwrap_err().to_string()
}

#[test]
fn plant_settings_are_checked_against_the_limits() {
    for dt in [MAX_DT * 2.0, MIN_DT / 2.0, 1e300] {
        let e = plant_err(PlantConfig {
            dt,
            ..Default::default()
        });
        assert_mentions(&e, &["dt", "MIN_DT, MAX_DT"]);
    }
    let e = plant_err(PlantConfig {
        substeps: usize::MAX,
        ..Default::default()
    });
    assert_mentions(&e, &["substeps", "MAX_SUBSTEPS"]);
    // The bounds themselves are fine.
    Plant::new(
        puma(),
        PlantConfig {
            dt: MAX_DT,
            substeps: MAX_SUBSTEPS,
            ..Default::default()
        },
    )
    .unwrap();
    // A limit list of the wrong length is refused even when the other actuation mode is
    // selected: the whole configuration is checked.
    let e = plant_err(PlantConfig {
        voltage_limits: Some(vec![10.0; 2]),
        ..Default::default()
    });
    assert_mentions(&e, &["voltage_limits", "2 values"]);
    let e = plant_err(PlantConfig {
        voltage_limits: Some(vec![-1.0; 6]),
        ..Default::default()
    });
    assert_mentions(&e, &["voltage_limits[0]", "-1"]);
}

#[test]
fn a_diverging_step_is_an_error_and_the_plant_keeps_its_state() {
    let mut plant = Plant::new(puma(), PlantConfig::default()).unwrap();
    let q0 = [0.1, 0.2, -0.3, 0.0, 0.4, 0.0];
    plant.reset(&q0, &[0.0; 6]).unwrap();
    plant.step(&[0.0; 6]).unwrap();
    let (q1, qd1, t1) = (plant.q().to_vec(), plant.qd().to_vec(), plant.time());
    // No torque limits: a command of 1e300 N m makes the state overflow.
    match plant.step(&[1e300; 6]) {
        Err(SimError::Diverged {
            state, value, t, ..
        }) => {
            assert!(["q", "qd", "qdd", "tau"].contains(&state), "{state}");
            assert!(!value.is_finite());
            assert_eq!(t, t1);
        }
        other => panic!("expected Diverged, got {other:?}"),
    }
    assert_eq!(plant.q(), &q1[..]);
    assert_eq!(plant.qd(), &qd1[..]);
    assert_eq!(plant.time(), t1);
    assert_eq!(plant.steps(), 1);
    assert!(
        plant
            .qdd()
            .iter()
            .chain(plant.applied())
            .all(|v| v.is_finite())
    );
    // The plant goes on from where it was.
    plant.step(&[0.0; 6]).unwrap();
    assert_eq!(plant.steps(), 2);
    // A huge (finite) velocity overflows the Coriolis terms inside the step: the error
    // names the state and the message says the state is kept.
    plant.reset(&q0, &[0.0, 1e200, 0.0, 0.0, 0.0, 0.0]).unwrap();
    let e = plant.step(&[0.0; 6]).unwrap_err();
    assert!(matches!(e, SimError::Diverged { .. }), "{e}");
    assert_mentions(&e.to_string(), &["diverged", "keeps its state"]);
    assert_eq!(plant.qd()[1], 1e200);
    assert_eq!(plant.time(), 0.0);
}

#[test]
fn sensor_settings_are_checked_even_when_ideal() {
    let model = puma();
    let err = |c: SensorConfig, dt: f64| Sensors::new(&model, dt, c).unwrap_err().to_string();
    assert_mentions(
        &err(
            SensorConfig {
                ideal: false,
                noise_std: 1e9,
                ..Default::default()
            },
            1e-3,
        ),
        &["sensors.noise_std", "1e9", "MAX_NOISE_STD"],
    );
    assert_mentions(
        &err(
            SensorConfig {
                counts_per_rev: Some(vec![1e5; 3]),
                ..Default::default()
            },
            1e-3,
        ),
        &["sensors.counts_per_rev", "3 values"],
    );
    assert_mentions(
        &err(
            SensorConfig {
                ideal: false,
                quantize: true,
                counts_per_rev: Some(vec![MAX_COUNTS_PER_REV * 10.0; 6]),
                ..Default::default()
            },
            1e-3,
        ),
        &["sensors.counts_per_rev[0]", "MAX_COUNTS_PER_REV"],
    );
    assert_mentions(
        &err(
            SensorConfig {
                ideal: false,
                quantize: true,
                counts_per_rev: Some(vec![1e-300; 6]),
                ..Default::default()
            },
            1e-3,
        ),
        &["sensors.counts_per_rev[0]", "1e-300"],
    );
    assert_mentions(&err(SensorConfig::default(), 10.0), &["dt", "MAX_DT"]);
}

#[test]
fn sensors_refuse_non_finite_states() {
    let model = puma();
    let mut s = Sensors::new(&model, 1e-3, SensorConfig::default()).unwrap();
    let mut m = Measurement::zeros(6);
    let mut qd = [0.0; 6];
    qd[2] = f64::NAN;
    let e = s.measure(&[0.0; 6], &qd, &[0.0; 6], &mut m).unwrap_err();
    assert_mentions(&e.to_string(), &["qd[2]", "NaN"]);
    assert!(m.qd.iter().all(|v| v.is_finite()));
    // Filtered differences of readings 1e308 apart overflow: refused, not returned.
    let mut f = Sensors::new(
        &model,
        1e-3,
        SensorConfig {
            ideal: false,
            ..Default::default()
        },
    )
    .unwrap();
    f.measure(&[-1e308; 6], &[0.0; 6], &[0.0; 6], &mut m)
        .unwrap();
    let e = f
        .measure(&[1e308; 6], &[0.0; 6], &[0.0; 6], &mut m)
        .unwrap_err();
    assert_mentions(&e.to_string(), &["measurement.qd[0]"]);
    // A wrong-sized output is an error, not a panic.
    let mut short = Measurement::zeros(6);
    short.qdd.truncate(2);
    assert!(
        f.measure(&[0.0; 6], &[0.0; 6], &[0.0; 6], &mut short)
            .is_err()
    );
}

fn pe(form: PeForm) -> PersistentExcitation {
    PersistentExcitation {
        a: vec![0.0; 6],
        b: vec![0.1; 6],
        w: 1.0,
        form,
    }
}

#[test]
fn trajectory_sizes_are_checked_before_allocating() {
    // The issue's `period = 1e9`: 1e12 samples of 6 joints would need 48 TB per quantity.
    let e = pe(PeForm::AsPrinted)
        .tabulate(1e-3, 1e9)
        .unwrap_err()
        .to_string();
    assert_mentions(&e, &["duration", "1e9", "MAX_TRAJECTORY_VALUES"]);
    let model = Model::load("crs_a460")
        .unwrap()
        .reduced(
            3,
            &[0.0; 3],
            invdyn_dynamics::edit::ReducedTool::LinkFrame(3),
        )
        .unwrap();
    let seed = [0.0, 1.0, 1.2];
    let e = to_joint_space(
        &model,
        &Figure8::thesis_ch6(1e9),
        &seed,
        &IkConversion::default(),
    )
    .unwrap_err()
    .to_string();
    assert_mentions(&e, &["duration", "MAX_TRAJECTORY_VALUES"]);
    let e = to_joint_space(
        &model,
        &Figure8::thesis_ch6(8.0),
        &seed,
        &IkConversion {
            duration: Some(f64::MAX),
            ..IkConversion::default()
        },
    )
    .unwrap_err()
    .to_string();
    assert_mentions(&e, &["duration", "MAX_TRAJECTORY_VALUES"]);
    let b = Babbling {
        lower: vec![-0.5; 3],
        upper: vec![0.5; 3],
        start: vec![0.0; 3],
        points: usize::MAX,
        move_time: 0.5,
        dwell_time: 1.5,
        amplitude: vec![0.05; 3],
        frequency: 1.0,
        seed: 1,
    };
    let e = b.tabulate(1e-3).unwrap_err().to_string();
    assert_mentions(&e, &["babbling.points", "MAX_TRAJECTORY_VALUES"]);
    let long = Babbling {
        points: 10,
        dwell_time: 1e9,
        ..b.clone()
    };
    let e = long.tabulate(1e-3).unwrap_err().to_string();
    assert_mentions(&e, &["babbling duration", "MAX_TRAJECTORY_VALUES"]);
    let e = pe(PeForm::Harmonics {
        terms: MAX_PE_TERMS + 1,
    })
    .tabulate(1e-3, 1.0)
    .unwrap_err()
    .to_string();
    assert_mentions(&e, &["pe.form.terms", "MAX_PE_TERMS"]);
    pe(PeForm::Harmonics {
        terms: MAX_PE_TERMS,
    })
    .tabulate(1e-3, 0.1)
    .unwrap();
    let e = pe(PeForm::AsPrinted)
        .tabulate(10.0, 100.0)
        .unwrap_err()
        .to_string();
    assert_mentions(&e, &["dt", "MAX_DT"]);
}

#[test]
fn deserialised_tables_are_validated() {
    let t = pe(PeForm::AsPrinted).tabulate(1e-3, 0.01).unwrap();
    let json = serde_json::to_value(&t).unwrap();
    let back: JointTrajectory = serde_json::from_value(json.clone()).unwrap();
    assert_eq!(back, t);
    let mut zero_dof = json.clone();
    zero_dof["dof"] = serde_json::json!(0);
    let e = serde_json::from_value::<JointTrajectory>(zero_dof)
        .unwrap_err()
        .to_string();
    assert_mentions(&e, &["samples"]);
    let mut short = json;
    short["qd"] = serde_json::json!([0.0]);
    assert!(serde_json::from_value::<JointTrajectory>(short).is_err());
}
