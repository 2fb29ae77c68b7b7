//! Proves that the hot paths allocate nothing once the workspace exists: RNE, full
//! inverse dynamics, M (CRBA), C qd, the Coriolis matrix, G, friction, forward dynamics
//! (rigid, full and from motor voltages), motor voltages, FK, Jacobian, link poses and energies. A counting global allocator
//! counts the allocations of the current thread only, so the test harness's own threads
//! cannot disturb the count. One test per binary (`docs/architecture.md`, "No allocation on hot paths").

use invdyn_dynamics::*;
use nalgebra::DMatrix;

#[path = "common/counting_alloc.rs"]
mod counting_alloc;

#[global_allocator]
static GLOBAL: counting_alloc::CountingAlloc = counting_alloc::CountingAlloc;

fn allocations<F: FnMut()>(f: F) -> usize {
    counting_alloc::allocations(f).0
}

#[test]
fn hot_paths_do_not_allocate() {
    let probe = allocations(|| {
        std::hint::black_box(vec![1u8; 3]);
    });
    assert_eq!(probe, 1, "the counter must see a Vec");
    for name in ["puma560", "crs_a460"] {
        let model = Model::load(name).unwrap();
        let urdf = urdf::from_urdf_str(robot_file::PUMA560_URDF, None).unwrap();
        for model in [&model, &urdf] {
            let n = model.dof();
            let mut ws = Workspace::new(model);
            let q: Vec<f64> = (0..n).map(|i| 0.1 * i as f64 - 0.2).collect();
            let qd: Vec<f64> = (0..n).map(|i| 0.3 - 0.1 * i as f64).collect();
            let qdd: Vec<f64> = (0..n).map(|i| 0.5 * i as f64).collect();
            let mut tau = vec![0.0; n];
            let mut out = vec![0.0; n];
            let mut m = DMatrix::zeros(n, n);
            let mut jac = DMatrix::zeros(6, n);
            let mut checks: Vec<(&str, usize)> = Vec::new();
            let mut run = |label: &'static str, f: &mut dyn FnMut()| {
                f(); // warm up (lazy statics, first-touch)
                checks.push((label, allocations(&mut *f)));
            };
            run("rne", &mut || {
                rne(model, &mut ws, &q, &qd, &qdd, &mut tau).unwrap()
            });
            run("inverse_dynamics", &mut || {
                inverse_dynamics(model, &mut ws, &q, &qd, &qdd, &mut tau).unwrap()
            });
            run("mass_matrix", &mut || {
                mass_matrix(model, &mut ws, &q, &mut m).unwrap()
            });
            run("mass_matrix_full", &mut || {
                mass_matrix_full(model, &mut ws, &q, &mut m).unwrap()
            });
            run("coriolis_torque", &mut || {
                coriolis_torque(model, &mut ws, &q, &qd, &mut out).unwrap()
            });
            run("coriolis_matrix", &mut || {
                coriolis_matrix(model, &mut ws, &q, &qd, &mut m).unwrap()
            });
            run("gravity_torque", &mut || {
                gravity_torque(model, &mut ws, &q, &mut out).unwrap()
            });
            run("friction_torque", &mut || {
                friction_torque(model, &qd, &mut out).unwrap()
            });
            run("forward_dynamics", &mut || {
                forward_dynamics(model, &mut ws, &q, &qd, &tau, &mut out).unwrap()
            });
            run("forward_dynamics_full", &mut || {
                forward_dynamics_full(model, &mut ws, &q, &qd, &tau, &mut out).unwrap()
            });
            run("solve_mass", &mut || {
                solve_mass(model, &mut ws, &q, &mut out, true).unwrap()
            });
            run("forward_kinematics", &mut || {
                forward_kinematics(model, &mut ws, &q).unwrap();
            });
            run("forward_kinematics_matrix", &mut || {
                kinematics::forward_kinematics_matrix(model, &mut ws, &q).unwrap();
            });
            run("jacobian", &mut || {
                jacobian(model, &mut ws, &q, &mut jac).unwrap()
            });
            run("fk_and_jacobian", &mut || {
                forward_kinematics_and_jacobian(model, &mut ws, &q, &mut jac).unwrap();
            });
            run("link_pose", &mut || {
                link_pose(model, &mut ws, &q, n - 1).unwrap();
            });
            run("energies", &mut || {
                kinetic_energy(model, &mut ws, &q, &qd).unwrap();
                potential_energy(model, &mut ws, &q).unwrap();
            });
            if model.has_motors() {
                run("motor_voltages", &mut || {
                    motor_voltages(model, &mut ws, &q, &qd, &qdd, &mut out).unwrap()
                });
                run("forward_dynamics_voltage", &mut || {
                    forward_dynamics_voltage(model, &mut ws, &q, &qd, &tau, &mut out).unwrap()
                });
            }
            let mut theta = vec![0.0; regressor::n_parameters(model)];
            regressor::parameters(model, &mut theta).unwrap();
            let mut estimate = (*model).clone();
            run("try_set_parameters", &mut || {
                assert!(estimate.try_set_parameters(&theta))
            });
            // An error path must not allocate either (no String in the error value).
            run("rne (error)", &mut || {
                assert!(rne(model, &mut ws, &q[..n - 1], &qd, &qdd, &mut tau).is_err())
            });
            for (label, count) in checks {
                assert_eq!(count, 0, "{name}: {label} allocated {count} times");
            }
        }
    }
}
