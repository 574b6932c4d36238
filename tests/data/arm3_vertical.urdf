<?xml version="1.0"?>
<!-- A three-link arm in a vertical plane (joints about y), for the walk-through test: URDF to a studied pair. -->
<robot name="arm3">
  <link name="base"/>
  <link name="link1">
    <inertial><origin xyz="0 0 0.15"/><mass value="1.0"/>
      <inertia ixx="0.008" ixy="0" ixz="0" iyy="0.008" iyz="0" izz="0.001"/></inertial>
  </link>
  <link name="link2">
    <inertial><origin xyz="0 0 0.125"/><mass value="0.8"/>
      <inertia ixx="0.0045" ixy="0" ixz="0" iyy="0.0045" iyz="0" izz="0.0006"/></inertial>
  </link>
  <link name="link3">
    <inertial><origin xyz="0 0 0.1"/><mass value="0.5"/>
      <inertia ixx="0.002" ixy="0" ixz="0" iyy="0.002" iyz="0" izz="0.0003"/></inertial>
  </link>
  <link name="tip"/>
  <joint name="shoulder" type="revolute"><parent link="base"/><child link="link1"/>
    <origin xyz="0 0 0.1"/><axis xyz="0 1 0"/><limit lower="-2.0" upper="2.0" effort="20" velocity="3"/></joint>
  <joint name="elbow" type="revolute"><parent link="link1"/><child link="link2"/>
    <origin xyz="0 0 0.3"/><axis xyz="0 1 0"/><limit lower="-2.5" upper="2.5" effort="10" velocity="3"/></joint>
  <joint name="wrist" type="revolute"><parent link="link2"/><child link="link3"/>
    <origin xyz="0 0 0.25"/><axis xyz="0 1 0"/><limit lower="-2.5" upper="2.5" effort="5" velocity="3"/></joint>
  <joint name="tip_joint" type="fixed"><parent link="link3"/><child link="tip"/><origin xyz="0 0 0.2"/></joint>
</robot>
