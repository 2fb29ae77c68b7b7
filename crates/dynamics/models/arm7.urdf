<?xml version="1.0"?>
<!--
  arm7: a SYNTHETIC 7-DOF revolute arm for tests, benches and examples of invdyn.

  Proportions are "KUKA-LWR-like" (a 7-joint S-R-S arm: shoulder at 0.36 m, upper arm
  0.40 m, forearm 0.40 m, wrist to flange 0.126 m, moving mass about 15 kg with the hand),
  but every number here was chosen by hand to be plausible: masses from aluminium-tube
  links with motors, centres of mass near the link centres, inertia tensors of the order
  of a solid cylinder of the link's size (all positive definite and obeying the triangle
  inequality of principal moments), joint limits, efforts and speeds in the range such
  arms have. It is NOT any product's kinematic or identified dynamic data and must not be
  used to control a real robot.

  What it exercises in a URDF loader:
  * joint axes that are not all z ("0 0 1", "0 1 0") and joint origins with non-trivial
    rpy (a yaw of pi before joint a4, a roll of +-pi/2 around the wrist joint a6);
  * inertial frames with an rpy rotation and products of inertia;
  * <dynamics damping friction> (viscous N m s/rad, Coulomb N m) on every joint;
  * fixed joints: link7 -> flange -> tool0 (the tip, massless, on the flange) and a fixed
    branch flange -> hand -> {finger_left, finger_right} that must be merged into link7.

  Chain, at q = 0 the arm stands straight up along the base z axis:
    base_link -a1(z)- link1 -a2(y)- link2 -a3(z)- link3 -a4(y, after yaw pi)- link4
    -a5(z)- link5 -a6(roll pi/2, axis z = parent -y)- link6 -a7(roll -pi/2, z)- link7
    =flange= flange =tool0= tool0,  flange =hand= hand =finger_*= finger_left, finger_right

  Units: SI (m, kg, kg m^2, rad, N m, rad/s).
-->
<robot name="arm7">
  <!-- Base: fixed to the world; its inertial does not enter the dynamics. -->
  <link name="base_link">
    <inertial>
      <origin xyz="0 0 0.06" rpy="0 0 0"/>
      <mass value="4.0"/>
      <inertia ixx="0.0160" ixy="0" ixz="0" iyy="0.0160" iyz="0" izz="0.0200"/>
    </inertial>
  </link>

  <joint name="a1" type="revolute">
    <parent link="base_link"/>
    <child link="link1"/>
    <origin xyz="0 0 0.1575" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.9670597283903604" upper="2.9670597283903604" effort="176" velocity="1.7104"/>
    <dynamics damping="0.25" friction="0.6"/>
  </joint>
  <link name="link1">
    <inertial>
      <origin xyz="0 -0.03 0.12" rpy="0 0 0"/>
      <mass value="2.7"/>
      <inertia ixx="0.0170" ixy="0" ixz="0" iyy="0.0163" iyz="0.0015" izz="0.0071"/>
    </inertial>
  </link>

  <joint name="a2" type="revolute">
    <parent link="link1"/>
    <child link="link2"/>
    <origin xyz="0 0 0.2025" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.0943951023931953" upper="2.0943951023931953" effort="176" velocity="1.7104"/>
    <dynamics damping="0.25" friction="0.6"/>
  </joint>
  <link name="link2">
    <inertial>
      <!-- inertial frame tilted by 0.1 rad about x: exercises the rotation of the tensor -->
      <origin xyz="0 0.03 0.08" rpy="0.1 0 0"/>
      <mass value="2.7"/>
      <inertia ixx="0.0180" ixy="0" ixz="0" iyy="0.0175" iyz="-0.0020" izz="0.0068"/>
    </inertial>
  </link>

  <joint name="a3" type="revolute">
    <parent link="link2"/>
    <child link="link3"/>
    <origin xyz="0 0 0.1975" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.9670597283903604" upper="2.9670597283903604" effort="110" velocity="1.7453"/>
    <dynamics damping="0.15" friction="0.4"/>
  </joint>
  <link name="link3">
    <inertial>
      <origin xyz="0 0.03 0.13" rpy="0 0 0"/>
      <mass value="2.5"/>
      <inertia ixx="0.0150" ixy="0.0001" ixz="0" iyy="0.0140" iyz="0.0012" izz="0.0050"/>
    </inertial>
  </link>

  <joint name="a4" type="revolute">
    <parent link="link3"/>
    <child link="link4"/>
    <!-- yaw of pi: the axis "0 1 0" of link4 is -y of link3 (the elbow bends the other way) -->
    <origin xyz="0 0 0.2025" rpy="0 0 3.141592653589793"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.0943951023931953" upper="2.0943951023931953" effort="110" velocity="2.2689"/>
    <dynamics damping="0.15" friction="0.4"/>
  </joint>
  <link name="link4">
    <inertial>
      <origin xyz="0 0.034 0.067" rpy="0 0 0"/>
      <mass value="2.5"/>
      <inertia ixx="0.0135" ixy="0" ixz="0" iyy="0.0130" iyz="0.0018" izz="0.0048"/>
    </inertial>
  </link>

  <joint name="a5" type="revolute">
    <parent link="link4"/>
    <child link="link5"/>
    <origin xyz="0 0 0.1845" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.9670597283903604" upper="2.9670597283903604" effort="110" velocity="2.4435"/>
    <dynamics damping="0.1" friction="0.3"/>
  </joint>
  <link name="link5">
    <inertial>
      <origin xyz="0.0001 0.021 0.076" rpy="0 0 0"/>
      <mass value="1.7"/>
      <inertia ixx="0.0090" ixy="0" ixz="0" iyy="0.0085" iyz="0.0010" izz="0.0030"/>
    </inertial>
  </link>

  <joint name="a6" type="revolute">
    <parent link="link5"/>
    <child link="link6"/>
    <!-- roll of +pi/2: link6's z axis (the joint axis) is -y of link5, its y axis is up -->
    <origin xyz="0 0 0.2155" rpy="1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.0943951023931953" upper="2.0943951023931953" effort="40" velocity="3.1416"/>
    <dynamics damping="0.05" friction="0.2"/>
  </joint>
  <link name="link6">
    <inertial>
      <origin xyz="0 0.02 0" rpy="0 0 0"/>
      <mass value="1.6"/>
      <inertia ixx="0.0040" ixy="0" ixz="0.0001" iyy="0.0030" iyz="0" izz="0.0038"/>
    </inertial>
  </link>

  <joint name="a7" type="revolute">
    <parent link="link6"/>
    <child link="link7"/>
    <!-- roll of -pi/2 back: link7's z axis is link6's y axis (along the forearm) -->
    <origin xyz="0 0.081 0" rpy="-1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.0543261909900767" upper="3.0543261909900767" effort="40" velocity="3.1416"/>
    <dynamics damping="0.05" friction="0.2"/>
  </joint>
  <link name="link7">
    <inertial>
      <origin xyz="0 0 0.02" rpy="0 0 0"/>
      <mass value="0.3"/>
      <inertia ixx="0.0003" ixy="0" ixz="0" iyy="0.0003" iyz="0" izz="0.0005"/>
    </inertial>
  </link>

  <!-- Mounting flange, fixed to link7; merged into link7 by the loader. -->
  <joint name="flange_joint" type="fixed">
    <parent link="link7"/>
    <child link="flange"/>
    <origin xyz="0 0 0.045" rpy="0 0 0"/>
  </joint>
  <link name="flange">
    <inertial>
      <origin xyz="0 0 0.005" rpy="0 0 0"/>
      <mass value="0.05"/>
      <inertia ixx="0.00001" ixy="0" ixz="0" iyy="0.00001" iyz="0" izz="0.00002"/>
    </inertial>
  </link>

  <!-- The tip: a massless frame on the flange (the ROS-Industrial `tool0` convention). -->
  <joint name="tool0_joint" type="fixed">
    <parent link="flange"/>
    <child link="tool0"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
  </joint>
  <link name="tool0"/>

  <!-- A fixed parallel-jaw hand, turned -45 deg about the flange axis, with two fixed
       fingers: a fixed branch off the chain, merged into link7. -->
  <joint name="hand_joint" type="fixed">
    <parent link="flange"/>
    <child link="hand"/>
    <origin xyz="0 0 0" rpy="0 0 -0.7853981633974483"/>
  </joint>
  <link name="hand">
    <inertial>
      <origin xyz="0 0 0.04" rpy="0 0 0"/>
      <mass value="0.73"/>
      <inertia ixx="0.0023" ixy="0" ixz="0" iyy="0.0006" iyz="0" izz="0.0021"/>
    </inertial>
  </link>

  <joint name="finger_left_joint" type="fixed">
    <parent link="hand"/>
    <child link="finger_left"/>
    <origin xyz="0 0.03 0.0584" rpy="0 0 0"/>
  </joint>
  <link name="finger_left">
    <inertial>
      <origin xyz="0 0.005 0.02" rpy="0 0 0"/>
      <mass value="0.015"/>
      <inertia ixx="0.0000024" ixy="0" ixz="0" iyy="0.0000024" iyz="0" izz="0.0000005"/>
    </inertial>
  </link>

  <joint name="finger_right_joint" type="fixed">
    <parent link="hand"/>
    <child link="finger_right"/>
    <origin xyz="0 -0.03 0.0584" rpy="0 0 3.141592653589793"/>
  </joint>
  <link name="finger_right">
    <inertial>
      <origin xyz="0 0.005 0.02" rpy="0 0 0"/>
      <mass value="0.015"/>
      <inertia ixx="0.0000024" ixy="0" ixz="0" iyy="0.0000024" iyz="0" izz="0.0000005"/>
    </inertial>
  </link>
</robot>
