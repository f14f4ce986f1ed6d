<?xml version="1.0"?>
<!--
  telerehab planar2: a 2-DOF planar upper-limb rehabilitation robot (the patient-side device of
  seeds 000/003, a Quanser-Rehab-like arm), moving in the horizontal plane.

  Kinematics: [lar] eq. (56): at q = 0 link 1 points along +Y and link 2 along +X (links
  perpendicular, far from the singularities at q2 = +-pi/2); both joint axes are vertical (+Z),
  so gravity (-Z) does no work and G(q) = 0.
  Serial (tree) chain with relative joint angles, as URDF and reduced-coordinate multibodies
  require; the real device drives link 2 through a parallelogram (absolute angle, eq. 55):
  theta_2m = q1 + q2 (eq. 51).

  Values and their source or reason:
  - link lengths l1 = 0.254 m, l2 = 0.2667 m: [lar] sec. V.B ("l1s = l1m = 0.254 m",
    "l2s = l2m = 0.2667 m").
  - link 2 + handle: inertia about joint 2 incl. motor armature = m2 lc2^2 + I2 + Ir2
    = 1.2 * 0.16^2 + 0.0052 + 0.0161 = 0.0520 kg m^2: [lar] Table I (M_m = 0.052 kg m^2
    for the actuated link of this robot). Mass 1.2 kg and COM at 0.16 m (the handle and
    F/T sensor sit at the tip): chosen to be consistent with that inertia.
  - link 1: aluminium link of 1.5 kg, COM at mid-length, I = m l^2/12 = 0.00806 kg m^2:
    estimate for a rehabilitation arm of this size.
  - armature (reflected rotor inertia) 0.0161 kg m^2 per joint: rest of Table I's M_m after
    the link; the same motor on both joints. Not a URDF element: given to the loader and the
    analytic model as a parameter (telerehab_sim::robot::RobotSpec).
  - damping 0.05 N m s/rad, Coulomb friction 0.02 N m: small ([lar] chooses to ignore the
    friction of this device's actuated link); non-zero so friction paths are exercised.
  - limits: q1 in [-1.0, 1.0] rad, q2 in [-1.3, 1.3] rad keep the handle in a ~0.5 m wide
    workspace and at least 0.27 rad from the singular q2 = +-pi/2; effort 20 N m gives > 30 N
    at the handle (the force saturation of [mtdpc] sec. VIII); velocity 10 rad/s.
-->
<robot name="planar2">
  <link name="base_link"/>

  <joint name="joint1" type="revolute">
    <parent link="base_link"/>
    <child link="link1"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1.0" upper="1.0" effort="20.0" velocity="10.0"/>
    <dynamics damping="0.05" friction="0.02"/>
  </joint>

  <link name="link1">
    <inertial>
      <origin xyz="0 0.127 0" rpy="0 0 0"/>
      <mass value="1.5"/>
      <inertia ixx="0.00806" ixy="0" ixz="0" iyy="0.0002" iyz="0" izz="0.00806"/>
    </inertial>
    <!-- A 4 cm thick bar along the link (used only when the plant's collisions are on). -->
    <collision>
      <origin xyz="0 0.127 0" rpy="-1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.02" length="0.254"/></geometry>
    </collision>
  </link>

  <joint name="joint2" type="revolute">
    <parent link="link1"/>
    <child link="link2"/>
    <origin xyz="0 0.254 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1.3" upper="1.3" effort="20.0" velocity="10.0"/>
    <dynamics damping="0.05" friction="0.02"/>
  </joint>

  <link name="link2">
    <inertial>
      <origin xyz="0.16 0 0" rpy="0 0 0"/>
      <mass value="1.2"/>
      <inertia ixx="0.0002" ixy="0" ixz="0" iyy="0.0052" iyz="0" izz="0.0052"/>
    </inertial>
    <collision>
      <origin xyz="0.13335 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.02" length="0.2667"/></geometry>
    </collision>
  </link>

  <!-- The handle with the F/T sensor: the end-effector frame at the tip of link 2. -->
  <joint name="handle_joint" type="fixed">
    <parent link="link2"/>
    <child link="handle"/>
    <origin xyz="0.2667 0 0" rpy="0 0 0"/>
  </joint>
  <link name="handle">
    <!-- The handle knob: a 3 cm sphere. -->
    <collision>
      <geometry><sphere radius="0.03"/></geometry>
    </collision>
  </link>
</robot>
