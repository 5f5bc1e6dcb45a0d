<?xml version="1.0"?>
<!--
  OpenMANIPULATOR-X (ROBOTIS RM-X52-TNM) holding a pen: written by the FGIL project.

  Kinematics (joint names, origins, axes, limits, dynamics tags, the gripper mimic) and every
  link inertial are ROBOTIS's, copied by hand (xacro expanded, prefix "") from
  github.com/ROBOTIS-GIT/open_manipulator, branch humble, commit
  84b68b219a0fa30b223ad7e3c268d1f11fa43577,
  open_manipulator_x_description/urdf/open_manipulator_x.urdf.xacro (Apache-2.0, Copyright
  ROBOTIS CO., LTD.; see LICENSE.upstream and SOURCES.md). ${-pi} / ${pi} are written
  -3.141592653589793 / 3.141592653589793; link2's inertial z "${0.018 + 2.9433464e-02}" is
  written 0.047433464.
  Left out of upstream: the world link and world_fixed joint (link1 is the root here), the
  Gazebo-only gripper_right_joint_mimic fixed joint and its massless dummy_mimic_fix link,
  and all meshes.
  The main/jazzy branch differs (joint1 origin z 0.0 instead of 0.017, effort 1000, gripper
  limits -0.011..0.02): see SOURCES.md for why this file follows humble.

  Geometry is the project's own: every visual is a box, the bounding box of the upstream STL
  mesh of that link (computed from the meshes at the same commit), placed at the upstream
  visual origin. No collision geometry for the arm (boxes this coarse would collide where the
  arm does not); the pen has one.

  Project choices (not from ROBOTIS): the pen (pen_link, 20 g, 12 cm, radius 6 mm, a solid
  cylinder) lies on the gripper's approach axis (+x of end_effector_link), centred on the
  end-effector point, so it spans 6 cm back and 6 cm forward of it; pen_nib_link is its tip,
  6 cm beyond end_effector_link (0.186 m from the joint4 axis), the tool point. end_effector_link
  and pen_link have the same orientation (x = approach); pen_nib_link is pitched by pi/2 about
  y so that its z is the approach axis, the nib frame convention of every FGIL arm (the pen
  down is nib z along world -z, nib x along world -x). With joint2 + joint3 + joint4 = pi/2
  the approach axis, and so the pen, points straight down.
-->
<robot name="open_manipulator_x_pen">
  <link name="link1">
    <inertial>
      <origin xyz="3.0876154e-04 0.0000000e+00 -1.2176461e-04" rpy="0 0 0"/>
      <mass value="7.9119962e-02"/>
      <inertia ixx="1.2505234e-05" ixy="0.0" ixz="-1.7855208e-07" iyy="2.1898364e-05" iyz="0.0" izz="1.9267361e-05"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.0202" rpy="0 0 0"/>
      <geometry><box size="0.0464 0.0286 0.0404"/></geometry>
    </visual>
  </link>
  <joint name="joint1" type="revolute">
    <parent link="link1"/>
    <child link="link2"/>
    <origin xyz="0.012 0.0 0.017" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit velocity="4.8" effort="1" lower="-3.141592653589793" upper="3.141592653589793"/>
    <dynamics damping="0.1"/>
  </joint>
  <link name="link2">
    <inertial>
      <origin xyz="-3.0184870e-04 5.4043684e-04 0.047433464" rpy="0 0 0"/>
      <mass value="9.8406837e-02"/>
      <inertia ixx="3.4543422e-05" ixy="-1.6031095e-08" ixz="-3.8375155e-07" iyy="3.2689329e-05" iyz="2.8511935e-08" izz="1.8850320e-05"/>
    </inertial>
    <visual>
      <origin xyz="0 0.0022 0.0509" rpy="0 0 0"/>
      <geometry><box size="0.047 0.0424 0.0638"/></geometry>
    </visual>
  </link>
  <joint name="joint2" type="revolute">
    <parent link="link2"/>
    <child link="link3"/>
    <origin xyz="0.0 0.0 0.0595" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit velocity="4.8" effort="1" lower="-1.5" upper="1.5"/>
    <dynamics damping="0.1"/>
  </joint>
  <link name="link3">
    <inertial>
      <origin xyz="1.0308393e-02 3.7743363e-04 1.0170197e-01" rpy="0 0 0"/>
      <mass value="1.3850917e-01"/>
      <inertia ixx="3.3055381e-04" ixy="-9.7940978e-08" ixz="-3.8505711e-05" iyy="3.4290447e-04" iyz="-1.5717516e-06" izz="6.0346498e-05"/>
    </inertial>
    <visual>
      <origin xyz="0.01365 0 0.06575" rpy="0 0 0"/>
      <geometry><box size="0.0673 0.052 0.1715"/></geometry>
    </visual>
  </link>
  <joint name="joint3" type="revolute">
    <parent link="link3"/>
    <child link="link4"/>
    <origin xyz="0.024 0 0.128" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit velocity="4.8" effort="1" lower="-1.5" upper="1.4"/>
    <dynamics damping="0.1"/>
  </joint>
  <link name="link4">
    <inertial>
      <origin xyz="9.0909590e-02 3.8929816e-04 2.2413279e-04" rpy="0 0 0"/>
      <mass value="1.3274562e-01"/>
      <inertia ixx="3.0654178e-05" ixy="-1.2764155e-06" ixz="-2.6874417e-07" iyy="2.4230292e-04" iyz="1.1559550e-08" izz="2.5155057e-04"/>
    </inertial>
    <visual>
      <origin xyz="0.06365 0 0" rpy="0 0 0"/>
      <geometry><box size="0.1673 0.0526 0.047"/></geometry>
    </visual>
  </link>
  <joint name="joint4" type="revolute">
    <parent link="link4"/>
    <child link="link5"/>
    <origin xyz="0.124 0.0 0.0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit velocity="4.8" effort="1" lower="-1.7" upper="1.97"/>
    <dynamics damping="0.1"/>
  </joint>
  <link name="link5">
    <inertial>
      <origin xyz="4.4206755e-02 3.6839985e-07 8.9142216e-03" rpy="0 0 0"/>
      <mass value="1.4327573e-01"/>
      <inertia ixx="8.0870749e-05" ixy="0.0" ixz="-1.0157896e-06" iyy="7.5980465e-05" iyz="0.0" izz="9.3127351e-05"/>
    </inertial>
    <visual>
      <origin xyz="0.0242 0 0.0084" rpy="0 0 0"/>
      <geometry><box size="0.0884 0.1286 0.0628"/></geometry>
    </visual>
  </link>
  <joint name="gripper_left_joint" type="prismatic">
    <parent link="link5"/>
    <child link="gripper_left_link"/>
    <origin xyz="0.0817 0.021 0.0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit velocity="4.8" effort="1" lower="-0.010" upper="0.019"/>
    <dynamics damping="0.1"/>
  </joint>
  <link name="gripper_left_link">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="1.0e-03"/>
      <inertia ixx="1.0e-06" ixy="0.0" ixz="0.0" iyy="1.0e-06" iyz="0.0" izz="1.0e-06"/>
    </inertial>
    <visual>
      <origin xyz="0.02095 0.00775 0" rpy="0 0 0"/>
      <geometry><box size="0.0881 0.0397 0.058"/></geometry>
    </visual>
  </link>
  <joint name="gripper_right_joint" type="prismatic">
    <parent link="link5"/>
    <child link="gripper_right_link"/>
    <origin xyz="0.0817 -0.021 0" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit velocity="4.8" effort="1" lower="-0.010" upper="0.019"/>
    <mimic joint="gripper_left_joint" multiplier="1"/>
    <dynamics damping="0.1"/>
  </joint>
  <link name="gripper_right_link">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="1.0e-03"/>
      <inertia ixx="1.0e-06" ixy="0.0" ixz="0.0" iyy="1.0e-06" iyz="0.0" izz="1.0e-06"/>
    </inertial>
    <visual>
      <origin xyz="0.02095 -0.00775 0" rpy="0 0 0"/>
      <geometry><box size="0.0881 0.0397 0.058"/></geometry>
    </visual>
  </link>
  <joint name="end_effector_joint" type="fixed">
    <parent link="link5"/>
    <child link="end_effector_link"/>
    <origin xyz="0.126 0.0 0.0" rpy="0 0 0"/>
  </joint>
  <link name="end_effector_link">
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><box size="0.01 0.01 0.01"/></geometry>
    </visual>
  </link>
  <!-- The pen (project's own): a solid cylinder of 20 g, length 0.12 m, radius 0.006 m, its axis
       along +x of pen_link (= +x of end_effector_link, the approach axis), centred on the
       end-effector point. Inertia about its centre: axial m r^2/2 = 3.6e-07 kg m^2, transverse
       m (3 r^2 + l^2)/12 = 2.418e-05 kg m^2. The cylinder primitive's axis is its local z, hence the
       pitch of pi/2 on the geometry (rotating local z onto +x). -->
  <joint name="pen_joint" type="fixed">
    <parent link="end_effector_link"/>
    <child link="pen_link"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
  </joint>
  <link name="pen_link">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.02"/>
      <inertia ixx="3.600000e-07" ixy="0" ixz="0" iyy="2.418000e-05" iyz="0" izz="2.418000e-05"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.006" length="0.12"/></geometry>
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.006" length="0.12"/></geometry>
    </collision>
  </link>
  <!-- The nib (project's own): the pen's tip, 0.06 m along the approach axis from the pen's
       centre, its z on the approach axis. A token 0.1 g point mass with the inertia of a 3 mm-radius solid sphere
       (2/5 m r^2 = 3.6e-10 kg m^2). -->
  <joint name="pen_nib_joint" type="fixed">
    <parent link="pen_link"/>
    <child link="pen_nib_link"/>
    <origin xyz="0.06 0 0" rpy="0 1.5707963267948966 0"/>
  </joint>
  <link name="pen_nib_link">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.0001"/>
      <inertia ixx="3.6e-10" ixy="0" ixz="0" iyy="3.6e-10" iyz="0" izz="3.6e-10"/>
    </inertial>
  </link>
</robot>
