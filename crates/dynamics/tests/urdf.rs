//! URDF loading: the PUMA 560 URDF against its DH model, fixed-joint merging, branch
//! selection and bad files; the URDFs written from the reference DH models against the
//! reference rigid-body torques.

mod common;

use common::{assert_close, matf, read_json};
use invdyn_dynamics::urdf::from_urdf_str;
use invdyn_dynamics::*;
use nalgebra::{DMatrix, Vector3};

const PUMA_URDF: &str = include_str!("../models/puma560.urdf");

/// Deterministic pseudo-random numbers in [-1, 1] (splitmix64).
struct Rng(u64);
impl Rng {
    fn next(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^= z >> 31;
        (z >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
    }
    fn vec(&mut self, n: usize, scale: f64) -> Vec<f64> {
        (0..n).map(|_| self.next() * scale).collect()
    }
}

#[test]
fn puma_urdf_matches_dh_model() {
    let dh = Model::load("puma560").unwrap();
    let urdf = from_urdf_str(PUMA_URDF, None).unwrap();
    assert_eq!(urdf.dof(), 6);
    let mut wa = Workspace::new(&dh);
    let mut wb = Workspace::new(&urdf);
    let mut rng = Rng(7);
    let (mut ta, mut tb) = ([0.0; 6], [0.0; 6]);
    let (mut ma, mut mb) = (DMatrix::zeros(6, 6), DMatrix::zeros(6, 6));
    for _ in 0..200 {
        let q = rng.vec(6, 3.0);
        let qd = rng.vec(6, 2.0);
        let qdd = rng.vec(6, 5.0);
        rne(&dh, &mut wa, &q, &qd, &qdd, &mut ta).unwrap();
        rne(&urdf, &mut wb, &q, &qd, &qdd, &mut tb).unwrap();
        for i in 0..6 {
            assert!(
                (ta[i] - tb[i]).abs() < 1e-10,
                "tau[{i}]: {} vs {}",
                ta[i],
                tb[i]
            );
        }
        mass_matrix(&dh, &mut wa, &q, &mut ma).unwrap();
        mass_matrix(&urdf, &mut wb, &q, &mut mb).unwrap();
        assert!((&ma - &mb).abs().max() < 1e-10);
        let fa = forward_kinematics(&dh, &mut wa, &q).unwrap();
        let fb = forward_kinematics(&urdf, &mut wb, &q).unwrap();
        assert!((fa.to_homogeneous() - fb.to_homogeneous()).abs().max() < 1e-10);
        // This URDF puts link frame i+1 at the joint i+1 origin: DH {i} turned by q_{i+1}.
        for l in 0..5 {
            let a = link_pose(&dh, &mut wa, &q, l).unwrap()
                * nalgebra::UnitQuaternion::from_axis_angle(&Vector3::z_axis(), q[l + 1]);
            let b = link_pose(&urdf, &mut wb, &q, l + 1).unwrap();
            assert!(
                (a.to_homogeneous() - b.to_homogeneous()).abs().max() < 1e-10,
                "link {l}"
            );
        }
    }
    // Limits are carried over.
    for (a, b) in dh.limits().zip(urdf.limits()) {
        let (a, b) = (a.unwrap(), b.unwrap());
        assert!((a[0] - b[0]).abs() < 1e-12 && (a[1] - b[1]).abs() < 1e-12);
    }
}

#[test]
fn reference_urdfs_reproduce_the_reference_rigid_torques() {
    // tests/data/*_from_dh.urdf hold the rigid bodies of the reference DH models; RNE on
    // them must give the reference files' `tau_rigid` (Robotics Toolbox 1.5.0).
    for name in ["puma560", "crs_a460"] {
        let path = common::data_dir().join(format!("{name}_from_dh.urdf"));
        let text = std::fs::read_to_string(&path).unwrap();
        let model = from_urdf_str(&text, None).unwrap();
        assert_eq!(model.dof(), 6, "{name}");
        let refd = read_json(&format!("{name}_reference.json"));
        let (q, qd, qdd) = (matf(&refd["q"]), matf(&refd["qd"]), matf(&refd["qdd"]));
        let want = matf(&refd["tau_rigid"]);
        let mut ws = Workspace::new(&model);
        let mut tau = [0.0; 6];
        for k in 0..q.len() {
            rne(&model, &mut ws, &q[k], &qd[k], &qdd[k], &mut tau).unwrap();
            assert_close(
                &format!("{name} tau_rigid[{k}]"),
                &tau,
                &want[k],
                1e-9,
                1e-9,
            );
        }
    }
}

/// A 3-joint arm with non-z axes; its last link carries a hand with two fingers on fixed
/// joints. `finger_joint` sets the type of the left finger's joint.
fn gripper_arm(finger_joint: &str, hand_joint: &str) -> String {
    format!(
        r#"<robot name="gripper_arm">
  <link name="base"/>
  <joint name="j1" type="revolute"><parent link="base"/><child link="l1"/>
    <origin xyz="0 0 0.3" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-3" upper="3" effort="100" velocity="2"/></joint>
  <link name="l1"><inertial><origin xyz="0 0.01 0.1" rpy="0.1 0.2 0.3"/><mass value="3"/>
    <inertia ixx="0.02" ixy="0.001" ixz="0" iyy="0.03" iyz="0.002" izz="0.01"/></inertial></link>
  <joint name="j2" type="revolute"><parent link="l1"/><child link="l2"/>
    <origin xyz="0 0.05 0.2" rpy="0.3 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-2" upper="2" effort="100" velocity="2"/></joint>
  <link name="l2"><inertial><origin xyz="0.2 0 0" rpy="0 0.4 0"/><mass value="2"/>
    <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.05" iyz="0" izz="0.05"/></inertial></link>
  <joint name="j3" type="revolute"><parent link="l2"/><child link="l3"/>
    <origin xyz="0.4 0 0" rpy="0 0 0.5"/><axis xyz="1 0 1"/>
    <limit lower="-2" upper="2" effort="100" velocity="2"/></joint>
  <link name="l3"><inertial><origin xyz="0.1 0 0" rpy="0 0 0"/><mass value="1"/>
    <inertia ixx="0.002" ixy="0" ixz="0" iyy="0.004" iyz="0" izz="0.004"/></inertial></link>
  <joint name="flange_joint" type="fixed"><parent link="l3"/><child link="tool0"/>
    <origin xyz="0.2 0 0" rpy="0 1.2 0"/></joint>
  <link name="tool0"/>
  <joint name="hand_joint" type="{hand_joint}"><parent link="tool0"/><child link="hand"/>
    <origin xyz="0 0 0.02" rpy="0 0 0.7"/><axis xyz="0 0 1"/>
    <limit lower="-1" upper="1" effort="10" velocity="1"/></joint>
  <link name="hand"><inertial><origin xyz="0 0 0.03" rpy="0 0 0"/><mass value="0.6"/>
    <inertia ixx="0.001" ixy="0" ixz="0" iyy="0.0008" iyz="0" izz="0.0005"/></inertial></link>
  <joint name="finger_l_joint" type="{finger_joint}"><parent link="hand"/><child link="finger_l"/>
    <origin xyz="0 0.03 0.06" rpy="0 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-0.04" upper="0.04" effort="10" velocity="0.1"/></joint>
  <link name="finger_l"><inertial><origin xyz="0 0 0.02" rpy="0 0 0"/><mass value="0.05"/>
    <inertia ixx="0.00001" ixy="0" ixz="0" iyy="0.00001" iyz="0" izz="0.000002"/></inertial></link>
  <joint name="finger_r_joint" type="fixed"><parent link="hand"/><child link="finger_r"/>
    <origin xyz="0 -0.03 0.06" rpy="0 0 3.0"/></joint>
  <link name="finger_r"><inertial><origin xyz="0 0 0.02" rpy="0 0 0"/><mass value="0.05"/>
    <inertia ixx="0.00001" ixy="0" ixz="0" iyy="0.00001" iyz="0" izz="0.000002"/></inertial></link>
</robot>"#
    )
}

#[test]
fn fixed_branches_merge_like_locked_joints() {
    // Merged model: hand and both fingers fixed, chain to tool0.
    let merged = from_urdf_str(&gripper_arm("fixed", "fixed"), Some("tool0")).unwrap();
    assert_eq!(merged.dof(), 3);
    // Same tree with the hand joint moving: holding it at q = qd = qdd = 0 must give the
    // same torques on j1..j3 (the hand is then computed as a separate body, not merged).
    let moving_hand = from_urdf_str(&gripper_arm("fixed", "revolute"), Some("hand")).unwrap();
    assert_eq!(moving_hand.dof(), 4);
    // And with a prismatic finger on the chain (tip = finger_l): the right finger is a
    // fixed branch of the hand, merged into it.
    let moving_finger =
        from_urdf_str(&gripper_arm("prismatic", "revolute"), Some("finger_l")).unwrap();
    assert_eq!(moving_finger.dof(), 5);
    assert_eq!(moving_finger.joints()[4].kind, JointKind::Prismatic);
    // Default tip (no name) works when the moving joints lie on one path.
    assert_eq!(
        from_urdf_str(&gripper_arm("fixed", "fixed"), None)
            .unwrap()
            .dof(),
        3
    );

    let mut w3 = Workspace::new(&merged);
    let mut w4 = Workspace::new(&moving_hand);
    let mut w5 = Workspace::new(&moving_finger);
    let mut rng = Rng(11);
    let (mut t3, mut t4, mut t5) = ([0.0; 3], [0.0; 4], [0.0; 5]);
    for _ in 0..100 {
        let q = rng.vec(3, 2.0);
        let qd = rng.vec(3, 2.0);
        let qdd = rng.vec(3, 5.0);
        let ext = |v: &[f64], n: usize| {
            let mut e = v.to_vec();
            e.resize(n, 0.0);
            e
        };
        rne(&merged, &mut w3, &q, &qd, &qdd, &mut t3).unwrap();
        rne(
            &moving_hand,
            &mut w4,
            &ext(&q, 4),
            &ext(&qd, 4),
            &ext(&qdd, 4),
            &mut t4,
        )
        .unwrap();
        rne(
            &moving_finger,
            &mut w5,
            &ext(&q, 5),
            &ext(&qd, 5),
            &ext(&qdd, 5),
            &mut t5,
        )
        .unwrap();
        for i in 0..3 {
            assert!(
                (t3[i] - t4[i]).abs() < 1e-12 * (1.0 + t3[i].abs()),
                "j{i}: {} vs {}",
                t3[i],
                t4[i]
            );
            assert!(
                (t3[i] - t5[i]).abs() < 1e-12 * (1.0 + t3[i].abs()),
                "j{i}: {} vs {}",
                t3[i],
                t5[i]
            );
        }
        // The tool frame is tool0 in all three (FK of tool0 = FK of hand's parent frame).
        let a = forward_kinematics(&merged, &mut w3, &q).unwrap();
        let b = link_pose(&moving_hand, &mut w4, &ext(&q, 4), 2).unwrap();
        let flange = nalgebra::Isometry3::from_parts(
            nalgebra::Translation3::new(0.2, 0.0, 0.0),
            nalgebra::UnitQuaternion::from_euler_angles(0.0, 1.2, 0.0),
        );
        assert!(
            ((b * flange).to_homogeneous() - a.to_homogeneous())
                .abs()
                .max()
                < 1e-12
        );
    }
    // Total mass and centre of mass of the merged last body (independent sum).
    let last = &merged.joints()[2].inertial;
    assert!((last.mass - (1.0 + 0.6 + 0.05 + 0.05)).abs() < 1e-12);
    // Gravity torque on j1 (vertical axis) is zero, and G(q) = dV/dq (2.22) with the
    // potential energy of the merged bodies, by central differences.
    let mut g3 = [0.0; 3];
    let q = [0.3, -0.4, 0.8];
    gravity_torque(&merged, &mut w3, &q, &mut g3).unwrap();
    assert!(g3[0].abs() < 1e-12);
    for i in 0..3 {
        let h = 1e-6;
        let (mut qp, mut qm) = (q, q);
        qp[i] += h;
        qm[i] -= h;
        let dv = (potential_energy(&merged, &mut w3, &qp).unwrap()
            - potential_energy(&merged, &mut w3, &qm).unwrap())
            / (2.0 * h);
        assert!(
            (dv - g3[i]).abs() < 1e-7,
            "G[{i}] = {} vs dV/dq = {dv}",
            g3[i]
        );
    }
}

#[test]
fn continuous_joint_and_friction_are_read() {
    let text = r#"<robot name="r"><link name="a"/>
      <joint name="j" type="continuous"><parent link="a"/><child link="b"/><axis xyz="0 0 -1"/>
        <dynamics damping="0.5" friction="0.2"/></joint>
      <link name="b"><inertial><origin xyz="0.1 0 0"/><mass value="1"/>
        <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial></link></robot>"#;
    let m = from_urdf_str(text, None).unwrap();
    assert_eq!(m.dof(), 1);
    assert_eq!(m.joints()[0].limits, None);
    let mut tau = [0.0];
    friction_torque(&m, &[2.0], &mut tau).unwrap();
    assert!((tau[0] - (0.5 * 2.0 + 0.2)).abs() < 1e-15);
    // The axis points down: a positive qdd turns the body about -z, torque sign follows.
    let mut ws = Workspace::new(&m);
    rne(&m, &mut ws, &[0.0], &[0.0], &[1.0], &mut tau).unwrap();
    assert!((tau[0] - (0.01 + 1.0 * 0.01)).abs() < 1e-15, "{}", tau[0]);
}

#[test]
fn bad_urdfs_are_clear_errors() {
    let expect = |text: &str, tip: Option<&str>, needle: &str| {
        let e = from_urdf_str(text, tip).unwrap_err().to_string();
        assert!(
            e.contains(needle),
            "error `{e}` does not mention `{needle}`"
        );
    };
    let link = |n: &str| format!(r#"<link name="{n}"/>"#);
    let joint = |n: &str, p: &str, c: &str| {
        format!(
            r#"<joint name="{n}" type="revolute"><parent link="{p}"/><child link="{c}"/><axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint>"#
        )
    };
    // A loop: c has two parents.
    let looped = format!(
        "<robot name='x'>{}{}{}{}{}{}</robot>",
        link("a"),
        link("b"),
        link("c"),
        joint("j1", "a", "b"),
        joint("j2", "b", "c"),
        joint("j3", "a", "c")
    );
    expect(&looped, None, "loop");
    // A loop with no root at all.
    let cycle = format!(
        "<robot name='x'>{}{}{}{}</robot>",
        link("a"),
        link("b"),
        joint("j1", "a", "b"),
        joint("j2", "b", "a")
    );
    expect(&cycle, None, "loop");
    let ok = format!(
        "<robot name='x'>{}{}{}</robot>",
        link("a"),
        link("b"),
        joint("j1", "a", "b")
    );
    assert!(from_urdf_str(&ok, Some("b")).is_ok());
    expect(&ok, Some("hand"), "tip link `hand`");
    expect(
        &format!(
            "<robot name='x'>{}{}</robot>",
            link("a"),
            joint("j1", "a", "zz")
        ),
        None,
        "missing child link `zz`",
    );
    expect("<robot name='x'><link name='a'>", None, "cannot parse");
    let neg = r#"<robot name="r"><link name="a"/>
      <joint name="j" type="revolute"><parent link="a"/><child link="b"/><axis xyz="0 0 1"/>
        <limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
      <link name="b"><inertial><mass value="-1"/>
        <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial></link></robot>"#;
    expect(neg, None, "link `b`.inertial.mass");
    let npd = neg
        .replace("value=\"-1\"", "value=\"1\"")
        .replace("iyy=\"0.01\"", "iyy=\"-0.5\"");
    expect(&npd, None, "positive semi-definite");
    let zero_axis = ok.replace("xyz=\"0 0 1\"", "xyz=\"0 0 0\"");
    expect(&zero_axis, None, "axis");
    // Two moving branches and no tip named.
    let two = format!(
        "<robot name='x'>{}{}{}{}{}</robot>",
        link("a"),
        link("b"),
        link("c"),
        joint("j1", "a", "b"),
        joint("j2", "a", "c")
    );
    expect(&two, None, "name the tip link");
    let m = from_urdf_str(&two, Some("c")).unwrap();
    assert_eq!(m.dof(), 1);
    assert_eq!(m.joints()[0].name, "j2");
    // Zero-mass links are fine, and a massless chain has a singular mass matrix: FD says so.
    let mut ws = Workspace::new(&m);
    let mut qdd = [0.0];
    let e = forward_dynamics(&m, &mut ws, &[0.0], &[0.0], &[1.0], &mut qdd).unwrap_err();
    assert!(matches!(e, DynamicsError::SingularMassMatrix { .. }), "{e}");
}
