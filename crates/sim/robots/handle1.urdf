<?xml version="1.0"?>
<!--
  telerehab handle1: a 1-DOF rotary handle, the actuated link of [lar]'s screwdriver task
  (sec. V.A): one vertical revolute axis, a lever to the handle's centre, horizontal plane.

  Kinematics: [lar] eq. (47): the handle moves along Y, p = l sin(theta), J = l cos(theta).

  Values and their source or reason:
  - lever l = 0.267 m: [lar] Table I (l_m).
  - inertia about the axis 0.052 kg m^2: [lar] Table I (M_m), identified on the device and
    so including the rotor: here m lc^2 + Izz = 0.6 * 0.2^2 + 0.028 = 0.052 with no armature.
    Mass 0.6 kg with COM at 0.2 m: chosen to match that inertia.
  - damping 0.01 N m s/rad, no Coulomb friction: [lar] ignores this link's friction; a
    small damping keeps the simulation physical.
  - limits +-0.6 rad (the small-angle region in which the task is "along Y"); effort 10 N m.
-->
<robot name="handle1">
  <link name="base_link"/>

  <joint name="joint1" type="revolute">
    <parent link="base_link"/>
    <child link="lever"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-0.6" upper="0.6" effort="10.0" velocity="10.0"/>
    <dynamics damping="0.01" friction="0.0"/>
  </joint>

  <link name="lever">
    <inertial>
      <origin xyz="0.2 0 0" rpy="0 0 0"/>
      <mass value="0.6"/>
      <inertia ixx="0.0001" ixy="0" ixz="0" iyy="0.028" iyz="0" izz="0.028"/>
    </inertial>
  </link>

  <joint name="handle_joint" type="fixed">
    <parent link="lever"/>
    <child link="handle"/>
    <origin xyz="0.267 0 0" rpy="0 0 0"/>
  </joint>
  <link name="handle"/>
</robot>
