<?xml version="1.0" encoding="utf-8"?>
<!--
  A SCARA arm (revolute, revolute, prismatic quill, continuous tool roll) with inertials of
  plausible size and deliberately non-diagonal inertia tensors and off-axis centres of mass.
  Written for cac-design as an example and test robot with a prismatic joint; not a
  commercial product.  Licence: BSD-3-Clause, as cac-design.
-->
<robot name="scara">
  <link name="base">
    <inertial>
      <mass value="6.0" />
      <origin xyz="0 0 0.2" rpy="0 0 0" />
      <inertia ixx="0.1" ixy="0" ixz="0" iyy="0.1" iyz="0" izz="0.05" />
    </inertial>
  </link>
  <joint name="shoulder" type="revolute">
    <parent link="base" />
    <child link="arm1" />
    <origin xyz="0 0 0.4" rpy="0 0 0" />
    <axis xyz="0 0 1" />
    <limit lower="-2.6" upper="2.6" effort="100" velocity="3.0" />
    <dynamics damping="0.8" friction="0.5" />
  </joint>
  <link name="arm1">
    <inertial>
      <mass value="3.2" />
      <origin xyz="0.16 0.01 0.03" rpy="0 0 0.1" />
      <inertia ixx="0.004" ixy="0.0004" ixz="-0.0002" iyy="0.041" iyz="0.0001" izz="0.043" />
    </inertial>
  </link>
  <joint name="elbow" type="revolute">
    <parent link="arm1" />
    <child link="arm2" />
    <origin xyz="0.35 0 0.05" rpy="0 0 0" />
    <axis xyz="0 0 1" />
    <limit lower="-2.4" upper="2.4" effort="60" velocity="3.0" />
    <dynamics damping="0.4" friction="0.3" />
  </joint>
  <link name="arm2">
    <inertial>
      <mass value="2.1" />
      <origin xyz="0.13 -0.008 -0.02" rpy="0.05 0 0" />
      <inertia ixx="0.003" ixy="-0.0003" ixz="0.0001" iyy="0.021" iyz="0.0" izz="0.022" />
    </inertial>
  </link>
  <joint name="quill" type="prismatic">
    <parent link="arm2" />
    <child link="spindle" />
    <origin xyz="0.3 0 0" rpy="0 0 0" />
    <axis xyz="0 0 -1" />
    <limit lower="0.0" upper="0.2" effort="200" velocity="0.5" />
    <dynamics damping="2.0" friction="1.0" />
  </joint>
  <link name="spindle">
    <inertial>
      <mass value="0.8" />
      <origin xyz="0.002 0.001 -0.1" rpy="0 0 0" />
      <inertia ixx="0.0028" ixy="0.0" ixz="0.00002" iyy="0.0028" iyz="0.0" izz="0.0002" />
    </inertial>
  </link>
  <joint name="roll" type="continuous">
    <parent link="spindle" />
    <child link="flange" />
    <origin xyz="0 0 -0.2" rpy="3.141592653589793 0 0" />
    <axis xyz="0 0 1" />
    <limit effort="10" velocity="6.0" />
    <dynamics damping="0.05" friction="0.02" />
  </joint>
  <link name="flange">
    <inertial>
      <mass value="0.4" />
      <origin xyz="0.01 0.0 0.03" rpy="0 0 0" />
      <inertia ixx="0.0003" ixy="0.00001" ixz="0.0" iyy="0.0004" iyz="0.0" izz="0.0002" />
    </inertial>
  </link>
  <joint name="tool_joint" type="fixed">
    <parent link="flange" />
    <child link="tool" />
    <origin xyz="0 0 0.08" rpy="0 0 0" />
  </joint>
  <link name="tool">
    <inertial>
      <mass value="0.25" />
      <origin xyz="0 0.01 0.02" rpy="0 0 0" />
      <inertia ixx="0.0001" ixy="0" ixz="0" iyy="0.0001" iyz="0" izz="0.00005" />
    </inertial>
  </link>
</robot>
