<?xml version="1.0"?>
<!--
  planar3: rmptree's own planar 3-link arm.

  Three revolute joints about z (parallel axes), so the arm moves in the x-y plane. Link lengths 0.5, 0.4 and
  0.3 m along each link's x axis; the fixed tip frame `ee` sits at the end of link 3. Links 1 and 2 are solid
  cylinders along x, link 3 a bar of square section (collision = visual, primitives only). The base is a
  pedestal (a cylinder about z, radius 0.06 m, height 0.1 m) just below the plane of motion.

  Inertias are about each link's centre of mass (at mid-link); for a cylinder of radius r and length L:
    I_xx = m r^2 / 2,  I_yy = I_zz = m (3 r^2 + L^2) / 12.
  Units: m, kg, kg m^2, rad, N m, rad/s.
-->
<robot name="planar3">
  <material name="grey">
    <color rgba="0.5 0.5 0.55 1"/>
  </material>
  <material name="orange">
    <color rgba="0.95 0.55 0.15 1"/>
  </material>

  <link name="base_link">
    <visual>
      <origin xyz="0 0 -0.08" rpy="0 0 0"/>
      <geometry>
        <cylinder radius="0.06" length="0.1"/>
      </geometry>
      <material name="grey"/>
    </visual>
    <collision>
      <origin xyz="0 0 -0.08" rpy="0 0 0"/>
      <geometry>
        <cylinder radius="0.06" length="0.1"/>
      </geometry>
    </collision>
    <inertial>
      <!-- 3 kg cylinder about z: I_zz = m r^2 / 2, I_xx = I_yy = m (3 r^2 + h^2) / 12 -->
      <origin xyz="0 0 -0.08" rpy="0 0 0"/>
      <mass value="3.0"/>
      <inertia ixx="0.0052" ixy="0" ixz="0" iyy="0.0052" iyz="0" izz="0.0054"/>
    </inertial>
  </link>

  <!-- link 1: 0.5 m, radius 0.03 m, 2.0 kg -->
  <joint name="joint1" type="revolute">
    <parent link="base_link"/>
    <child link="link1"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.8" upper="2.8" effort="60" velocity="2.0"/>
  </joint>
  <link name="link1">
    <visual>
      <!-- a cylinder's axis is its z: turned onto x and centred on the link -->
      <origin xyz="0.25 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry>
        <cylinder radius="0.03" length="0.5"/>
      </geometry>
      <material name="orange"/>
    </visual>
    <collision>
      <origin xyz="0.25 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry>
        <cylinder radius="0.03" length="0.5"/>
      </geometry>
    </collision>
    <inertial>
      <origin xyz="0.25 0 0" rpy="0 0 0"/>
      <mass value="2.0"/>
      <inertia ixx="0.0009" ixy="0" ixz="0" iyy="0.042117" iyz="0" izz="0.042117"/>
    </inertial>
  </link>

  <!-- link 2: 0.4 m, radius 0.025 m, 1.5 kg -->
  <joint name="joint2" type="revolute">
    <parent link="link1"/>
    <child link="link2"/>
    <origin xyz="0.5 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.8" upper="2.8" effort="40" velocity="2.0"/>
  </joint>
  <link name="link2">
    <visual>
      <origin xyz="0.2 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry>
        <cylinder radius="0.025" length="0.4"/>
      </geometry>
      <material name="grey"/>
    </visual>
    <collision>
      <origin xyz="0.2 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry>
        <cylinder radius="0.025" length="0.4"/>
      </geometry>
    </collision>
    <inertial>
      <origin xyz="0.2 0 0" rpy="0 0 0"/>
      <mass value="1.5"/>
      <inertia ixx="0.00046875" ixy="0" ixz="0" iyy="0.020234" iyz="0" izz="0.020234"/>
    </inertial>
  </link>

  <!-- link 3: 0.3 m, a 0.04 x 0.04 m box section, 1.0 kg -->
  <joint name="joint3" type="revolute">
    <parent link="link2"/>
    <child link="link3"/>
    <origin xyz="0.4 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.8" upper="2.8" effort="20" velocity="2.0"/>
  </joint>
  <link name="link3">
    <visual>
      <origin xyz="0.15 0 0" rpy="0 0 0"/>
      <geometry>
        <box size="0.3 0.04 0.04"/>
      </geometry>
      <material name="orange"/>
    </visual>
    <collision>
      <origin xyz="0.15 0 0" rpy="0 0 0"/>
      <geometry>
        <box size="0.3 0.04 0.04"/>
      </geometry>
    </collision>
    <inertial>
      <!-- box: I_xx = m (0.04^2 + 0.04^2) / 12, I_yy = I_zz = m (0.3^2 + 0.04^2) / 12 -->
      <origin xyz="0.15 0 0" rpy="0 0 0"/>
      <mass value="1.0"/>
      <inertia ixx="0.00026667" ixy="0" ixz="0" iyy="0.0076333" iyz="0" izz="0.0076333"/>
    </inertial>
  </link>

  <!-- the tip: a frame at the end of link 3, no geometry -->
  <joint name="ee_joint" type="fixed">
    <parent link="link3"/>
    <child link="ee"/>
    <origin xyz="0.3 0 0" rpy="0 0 0"/>
  </joint>
  <link name="ee"/>
</robot>
