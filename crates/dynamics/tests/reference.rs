//! Every field of the independent reference files in `tests/data/` (Robotics Toolbox
//! 1.5.0, cross-checked with Pinocchio 4.1) reproduced to 1e-9 absolute + 1e-9 relative.

mod common;

use common::{assert_close, matf, read_json, vecf};
use invdyn_dynamics::drive::DcMotor;
use invdyn_dynamics::*;
use nalgebra::DMatrix;
use serde_json::Value;

const ABS: f64 = 1e-9;
const REL: f64 = 1e-9;

fn flat<R: nalgebra::Dim, C: nalgebra::Dim, S: nalgebra::RawStorage<f64, R, C>>(
    m: &nalgebra::Matrix<f64, R, C, S>,
) -> Vec<f64> {
    // row-major, as the reference files
    let mut v = Vec::with_capacity(m.len());
    for i in 0..m.nrows() {
        for j in 0..m.ncols() {
            v.push(m[(i, j)]);
        }
    }
    v
}

fn flat_ref(v: &Value) -> Vec<f64> {
    matf(v).into_iter().flatten().collect()
}

/// The reference's "rigid" model: friction and armature removed.
fn rigid(model: &Model) -> Model {
    model.without_friction().without_armature()
}

fn check_robot(name: &str, file: &str) {
    let refd = read_json(file);
    let full = Model::load(name).unwrap();
    let rigid = rigid(&full);
    let n = full.dof();
    let mut ws = Workspace::new(&full);
    let count = refd["q"].as_array().unwrap().len();
    assert!(count >= 100);
    let mut tau = vec![0.0; n];
    let mut m = DMatrix::zeros(n, n);
    let mut jac = DMatrix::zeros(6, n);
    for k in 0..count {
        let q = vecf(&refd["q"][k]);
        let qd = vecf(&refd["qd"][k]);
        let qdd = vecf(&refd["qdd"][k]);
        let at = |f: &str| format!("{name} sample {k} {f}");

        rne(&full, &mut ws, &q, &qd, &qdd, &mut tau).unwrap();
        assert_close(
            &at("tau_rigid"),
            &tau,
            &vecf(&refd["tau_rigid"][k]),
            ABS,
            REL,
        );
        rne(&rigid, &mut ws, &q, &qd, &qdd, &mut tau).unwrap();
        assert_close(
            &at("tau_rigid (rigid model)"),
            &tau,
            &vecf(&refd["tau_rigid"][k]),
            ABS,
            REL,
        );

        inverse_dynamics(&full, &mut ws, &q, &qd, &qdd, &mut tau).unwrap();
        assert_close(&at("tau_full"), &tau, &vecf(&refd["tau_full"][k]), ABS, REL);

        friction_torque(&full, &qd, &mut tau).unwrap();
        let fr: Vec<f64> = vecf(&refd["tau_friction"][k]).iter().map(|v| -v).collect();
        assert_close(&at("-tau_friction"), &tau, &fr, ABS, REL);

        mass_matrix(&full, &mut ws, &q, &mut m).unwrap();
        assert_close(
            &at("M_rigid"),
            &flat(&m),
            &flat_ref(&refd["M_rigid"][k]),
            ABS,
            REL,
        );
        mass_matrix_full(&full, &mut ws, &q, &mut m).unwrap();
        assert_close(
            &at("M_full"),
            &flat(&m),
            &flat_ref(&refd["M_full"][k]),
            ABS,
            REL,
        );

        coriolis_torque(&full, &mut ws, &q, &qd, &mut tau).unwrap();
        assert_close(&at("Cqd"), &tau, &vecf(&refd["Cqd"][k]), ABS, REL);
        if refd.get("C").is_some() {
            coriolis_matrix(&full, &mut ws, &q, &qd, &mut m).unwrap();
            assert_close(&at("C"), &flat(&m), &flat_ref(&refd["C"][k]), ABS, REL);
        }

        gravity_torque(&full, &mut ws, &q, &mut tau).unwrap();
        assert_close(&at("g"), &tau, &vecf(&refd["g"][k]), ABS, REL);

        let (r, p) = kinematics::forward_kinematics_matrix(&full, &mut ws, &q).unwrap();
        let mut t = DMatrix::identity(4, 4);
        t.view_mut((0, 0), (3, 3)).copy_from(&r);
        t.view_mut((0, 3), (3, 1)).copy_from(&p);
        assert_close(
            &at("fkine"),
            &flat(&t),
            &flat_ref(&refd["fkine"][k]),
            ABS,
            REL,
        );
        let iso = forward_kinematics(&full, &mut ws, &q).unwrap();
        assert_close(
            &at("fkine (isometry)"),
            &flat(&iso.to_homogeneous()),
            &flat_ref(&refd["fkine"][k]),
            ABS,
            REL,
        );

        jacobian(&full, &mut ws, &q, &mut jac).unwrap();
        assert_close(
            &at("jacob0"),
            &flat(&jac),
            &flat_ref(&refd["jacob0"][k]),
            ABS,
            REL,
        );

        if let Some(tin) = refd.get("tau_in_rigid") {
            forward_dynamics(&full, &mut ws, &q, &qd, &vecf(&tin[k]), &mut tau).unwrap();
            assert_close(
                &at("accel_rigid"),
                &tau,
                &vecf(&refd["accel_rigid"][k]),
                ABS,
                REL,
            );
            forward_dynamics_full(&full, &mut ws, &q, &qd, &vecf(&refd["tau_in"][k]), &mut tau)
                .unwrap();
            assert_close(
                &at("accel_full"),
                &tau,
                &vecf(&refd["accel_full"][k]),
                ABS,
                REL,
            );
        }

        if let Some(v) = refd.get("v_m") {
            // Whole-arm functions: voltages for the motion, and the motion from voltages.
            let mut volts = vec![0.0; n];
            motor_voltages(&full, &mut ws, &q, &qd, &qdd, &mut volts).unwrap();
            assert_close(&at("v_m (motor_voltages)"), &volts, &vecf(&v[k]), ABS, REL);
            let mut acc = vec![0.0; n];
            forward_dynamics_voltage(&full, &mut ws, &q, &qd, &volts, &mut acc).unwrap();
            assert_close(&at("qdd from v_m"), &acc, &qdd, 1e-9, 1e-9);

            // v = r_a/(g_r k_m) (tau_rigid + tau_coulomb + g_r^2 J_m qdd + g_r^2 (B_m + k_b k_m/r_a) qd)
            rne(&full, &mut ws, &q, &qd, &qdd, &mut tau).unwrap();
            let want = vecf(&v[k]);
            for (i, j) in full.joints().iter().enumerate() {
                let motor: &DcMotor = j.motor.as_ref().unwrap();
                let coulomb = j.drive.friction_torque(qd[i]) - j.drive.joint_viscous() * qd[i];
                let got = motor.voltage(&j.drive, tau[i] + coulomb, qd[i], qdd[i]);
                assert_close(&at(&format!("v_m[{i}]")), &[got], &[want[i]], ABS, REL);
                // and the forward direction of (2.29) gives the torque back
                let back = motor.joint_torque(&j.drive, got, qd[i]) - j.drive.armature() * qdd[i];
                assert_close(&at("v_m inverse"), &[back], &[tau[i] + coulomb], 1e-9, 1e-9);
            }
        }
    }
}

#[test]
fn puma560_matches_robotics_toolbox() {
    check_robot("puma560", "puma560_reference.json");
}

#[test]
fn crs_a460_matches_robotics_toolbox() {
    check_robot("crs_a460", "crs_a460_reference.json");
}

#[test]
fn puma560_named_poses() {
    let refd = read_json("puma560_reference.json");
    let model = Model::load("puma560").unwrap();
    let mut ws = Workspace::new(&model);
    let poses = refd["named_poses"].as_object().unwrap();
    assert!(poses.len() >= 4);
    let mut m = DMatrix::zeros(6, 6);
    let mut g = [0.0; 6];
    for (name, p) in poses {
        let q = vecf(&p["q"]);
        assert_close(
            &format!("pose {name} q"),
            model.pose(name).unwrap(),
            &q,
            0.0,
            0.0,
        );
        for (field, value) in p.as_object().unwrap() {
            let want = match value.as_array() {
                Some(a) if a.first().is_some_and(|x| x.is_array()) => flat_ref(value),
                Some(_) => vecf(value),
                None => continue,
            };
            let got = match field.as_str() {
                "q" => continue,
                "g" => {
                    gravity_torque(&model, &mut ws, &q, &mut g).unwrap();
                    g.to_vec()
                }
                "M_rigid" => {
                    mass_matrix(&model, &mut ws, &q, &mut m).unwrap();
                    flat(&m)
                }
                "M_full" => {
                    mass_matrix_full(&model, &mut ws, &q, &mut m).unwrap();
                    flat(&m)
                }
                "fkine" => {
                    let iso = forward_kinematics(&model, &mut ws, &q).unwrap();
                    flat(&iso.to_homogeneous())
                }
                "jacob0" => {
                    let mut j = DMatrix::zeros(6, 6);
                    jacobian(&model, &mut ws, &q, &mut j).unwrap();
                    flat(&j)
                }
                other => panic!("named pose field `{other}` not checked by this test"),
            };
            assert_close(&format!("pose {name} {field}"), &got, &want, ABS, REL);
        }
    }
}
