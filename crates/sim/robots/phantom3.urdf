<?xml version="1.0"?>
<!--
  telerehab phantom3: a 3-DOF Phantom-Premium-1.5-like spatial haptic device (the therapist
  side of [aan] sec. 6), usable with joint 3 locked (then a 2-DOF device whose task
  coordinates are the horizontal x-y position of the tip).

  Kinematics (Z up, gravity -Z): joint1 yaw about +Z; joint2 shoulder pitch and joint3 elbow
  pitch about -Y of their frames, so positive angles raise the arm. At q = 0 the upper arm is
  horizontal along +X and the forearm points straight down: the home posture of the Phantom
  (Cavusoglu, Feygin, Tendick 2002, [aan] ref. [56]), there with the absolute forearm angle
  theta3 = q2 + q3. Tip: r = l1 cos q2 + l2 sin(q2 + q3), z = l1 sin q2 - l2 cos(q2 + q3),
  x = r cos q1, y = r sin q1. The real device drives the forearm by a cable capstan and a
  parallelogram with counterweights; this tree (serial) chain keeps its geometry, masses of
  the same order and no counterweight: gravity compensation is the controller's job.

  Values and their source or reason:
  - l1 = l2 = 0.215 m: Phantom 1.5 link lengths (Cavusoglu et al. 2002).
  - link masses 0.08 kg (upper arm) and 0.05 kg (forearm, with gimbal), slender-rod inertias
    m l^2/12 about the COM: light aluminium tubes; the resulting apparent tip mass
    (~0.1 kg at home) is of the order of the maker's "< 75 g" with counterweights.
  - turret Izz 0.002 kg m^2: estimate (the turret carries two motors on its axis).
  - armature 1.5e-4 kg m^2 per joint (not a URDF element; see RobotSpec): a ~1e-6 kg m^2
    rotor through a ~12:1 capstan.
  - damping 0.002 N m s/rad, Coulomb 0.004 N m: low-friction capstan drives.
  - limits: yaw +-1.0 rad, q2 in [-0.5, 1.2] rad, q3 in [-0.9, 0.9] rad (the forearm never
    aligns with the upper arm, the singularity q3 = -pi/2 +- pi); effort 8 N m, i.e. ~37 N
    at the tip (the Premium 1.5 High Force's 37.5 N peak), enough to cancel a therapist's
    push as the two-channel architecture requires ([mtdpc] eq. 10).
-->
<robot name="phantom3">
  <link name="base_link"/>

  <joint name="joint1" type="revolute">
    <parent link="base_link"/>
    <child link="turret"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1.0" upper="1.0" effort="8.0" velocity="20.0"/>
    <dynamics damping="0.002" friction="0.004"/>
  </joint>

  <link name="turret">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.3"/>
      <inertia ixx="0.002" ixy="0" ixz="0" iyy="0.002" iyz="0" izz="0.002"/>
    </inertial>
  </link>

  <joint name="joint2" type="revolute">
    <parent link="turret"/>
    <child link="upper_arm"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-0.5" upper="1.2" effort="8.0" velocity="20.0"/>
    <dynamics damping="0.002" friction="0.004"/>
  </joint>

  <link name="upper_arm">
    <inertial>
      <origin xyz="0.1075 0 0" rpy="0 0 0"/>
      <mass value="0.08"/>
      <inertia ixx="0.000002" ixy="0" ixz="0" iyy="0.000308" iyz="0" izz="0.000308"/>
    </inertial>
  </link>

  <joint name="joint3" type="revolute">
    <parent link="upper_arm"/>
    <child link="forearm"/>
    <origin xyz="0.215 0 0" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-0.9" upper="0.9" effort="8.0" velocity="20.0"/>
    <dynamics damping="0.002" friction="0.004"/>
  </joint>

  <link name="forearm">
    <inertial>
      <origin xyz="0 0 -0.1" rpy="0 0 0"/>
      <mass value="0.05"/>
      <inertia ixx="0.000193" ixy="0" ixz="0" iyy="0.000193" iyz="0" izz="0.000001"/>
    </inertial>
  </link>

  <!-- The stylus gimbal with the F/T sensor: the end-effector frame at the forearm's tip. -->
  <joint name="stylus_joint" type="fixed">
    <parent link="forearm"/>
    <child link="stylus"/>
    <origin xyz="0 0 -0.215" rpy="0 0 0"/>
  </joint>
  <link name="stylus"/>
</robot>
