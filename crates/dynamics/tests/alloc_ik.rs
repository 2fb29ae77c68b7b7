//! Proves that `inverse_kinematics` performs no heap allocation once the workspace is
//! made (position-only and full-pose targets, with and without joint limits).
//!
//! The counting allocator counts only allocations made by the thread that enabled
//! counting, so the test harness's other threads cannot interfere; the file holds exactly
//! one `#[test]`.

use invdyn_dynamics::ik::{IkOptions, IkTarget, inverse_kinematics};
use invdyn_dynamics::{Model, Workspace, forward_kinematics};

#[path = "common/counting_alloc.rs"]
mod counting_alloc;

#[global_allocator]
static GLOBAL: counting_alloc::CountingAlloc = counting_alloc::CountingAlloc;

use counting_alloc::allocations as allocations_in;

#[test]
fn inverse_kinematics_does_not_allocate() {
    // The counter works: a Vec allocation is seen.
    let (seen, v) = allocations_in(|| vec![1.0_f64; 16]);
    assert!(seen >= 1, "counting allocator saw no allocation");
    drop(v);

    for robot in ["puma560", "crs_a460"] {
        let model = Model::load(robot).unwrap();
        let mut ws = Workspace::new(&model);
        let q_goal = [0.3, 0.9, -1.2, 0.2, 0.7, -0.4];
        let goal = forward_kinematics(&model, &mut ws, &q_goal).unwrap();
        let q_init = [0.45, 0.75, -1.05, 0.35, 0.55, -0.25];
        let mut q = [0.0; 6];
        let cases = [
            (IkTarget::Pose(goal), true),
            (IkTarget::Pose(goal), false),
            (IkTarget::Position(goal.translation.vector), true),
            (IkTarget::Position(goal.translation.vector), false),
        ];
        for (target, respect_limits) in cases {
            let options = IkOptions {
                respect_limits,
                ..IkOptions::default()
            };
            let (count, res) = allocations_in(|| {
                inverse_kinematics(&model, &mut ws, &target, &q_init, &options, &mut q)
            });
            let sol = res.unwrap();
            assert!(sol.iterations >= 1);
            assert_eq!(
                count, 0,
                "{robot} {target:?}: inverse_kinematics allocated {count} times"
            );
        }
        // A failing solve (unreachable target) does not allocate either.
        let far = IkTarget::Position(nalgebra::Vector3::new(5.0, 0.0, 0.5));
        let (count, res) = allocations_in(|| {
            inverse_kinematics(
                &model,
                &mut ws,
                &far,
                &q_init,
                &IkOptions::default(),
                &mut q,
            )
        });
        assert!(res.is_err());
        assert_eq!(count, 0, "{robot}: failing inverse_kinematics allocated");
    }
}
