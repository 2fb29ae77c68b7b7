//! The synthetic 7-DOF URDF arm (`models/arm7.urdf`: axes along y and z, rpy origins,
//! rotated inertial frames, a fixed flange, tool and a fixed hand with two fingers)
//! against Pinocchio 4.1 (values in `tests/data/arm7_pinocchio.json`, written by
//! `tools/pinocchio_reference.py`).

mod common;

use common::{assert_close, matf, vecf};
use invdyn_dynamics::*;
use nalgebra::DMatrix;

const TOL: f64 = 1e-9;

fn row_major(m: &DMatrix<f64>) -> Vec<f64> {
    (0..m.nrows())
        .flat_map(|i| (0..m.ncols()).map(move |j| m[(i, j)]))
        .collect()
}

#[test]
fn arm7_matches_pinocchio() {
    let path =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/arm7_pinocchio.json");
    let refd: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap();
    let model = urdf::from_urdf_str(include_str!("../models/arm7.urdf"), Some("tool0")).unwrap();
    assert_eq!(model.dof(), 7);
    let mut ws = Workspace::new(&model);
    let n = 7;
    let (mut tau, mut m, mut jac) = (vec![0.0; n], DMatrix::zeros(n, n), DMatrix::zeros(6, n));
    let count = refd["q"].as_array().unwrap().len();
    assert_eq!(count, 50);
    for k in 0..count {
        let q = vecf(&refd["q"][k]);
        let qd = vecf(&refd["qd"][k]);
        let qdd = vecf(&refd["qdd"][k]);
        let at = |f: &str| format!("arm7 sample {k} {f}");
        let flat = |f: &str| {
            matf(&refd[f][k])
                .into_iter()
                .flatten()
                .collect::<Vec<f64>>()
        };
        rne(&model, &mut ws, &q, &qd, &qdd, &mut tau).unwrap();
        assert_close(&at("rnea"), &tau, &vecf(&refd["tau"][k]), TOL, TOL);
        mass_matrix(&model, &mut ws, &q, &mut m).unwrap();
        assert_close(&at("crba"), &row_major(&m), &flat("M"), TOL, TOL);
        let mut c = vec![0.0; n];
        let mut g = vec![0.0; n];
        coriolis_torque(&model, &mut ws, &q, &qd, &mut c).unwrap();
        gravity_torque(&model, &mut ws, &q, &mut g).unwrap();
        let nle: Vec<f64> = c.iter().zip(&g).map(|(a, b)| a + b).collect();
        assert_close(&at("nle"), &nle, &vecf(&refd["nle"][k]), TOL, TOL);
        assert_close(&at("gravity"), &g, &vecf(&refd["g"][k]), TOL, TOL);
        forward_dynamics(
            &model,
            &mut ws,
            &q,
            &qd,
            &vecf(&refd["tau_in"][k]),
            &mut tau,
        )
        .unwrap();
        assert_close(&at("aba"), &tau, &vecf(&refd["accel"][k]), 1e-8, 1e-9);
        let t = forward_kinematics(&model, &mut ws, &q)
            .unwrap()
            .to_homogeneous();
        let t = DMatrix::from_iterator(4, 4, t.iter().copied());
        assert_close(&at("tool0 pose"), &row_major(&t), &flat("tool"), TOL, TOL);
        jacobian(&model, &mut ws, &q, &mut jac).unwrap();
        assert_close(
            &at("tool0 jacobian"),
            &row_major(&jac),
            &flat("jacobian"),
            TOL,
            TOL,
        );
    }
}
