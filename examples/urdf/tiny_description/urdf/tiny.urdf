<?xml version="1.0"?>
<!-- A two-joint example robot with mesh geometry: an STL found through package://, an OBJ through a
     relative path. Load it with:
     harness robot info (with) urdf examples/urdf/tiny_description/urdf/tiny.urdf and package root examples/urdf -->
<robot name="tiny">
  <link name="base">
    <inertial><mass value="2.0"/><inertia ixx="0.005" ixy="0" ixz="0" iyy="0.005" iyz="0" izz="0.008"/></inertial>
    <visual><geometry><mesh filename="package://tiny_description/meshes/base.stl"/></geometry></visual>
    <collision><geometry><mesh filename="package://tiny_description/meshes/base.stl"/></geometry></collision>
  </link>
  <link name="arm">
    <inertial><origin xyz="0 0 0.1"/><mass value="0.5"/><inertia ixx="0.002" ixy="0" ixz="0" iyy="0.002" iyz="0" izz="0.0001"/></inertial>
    <visual><geometry><mesh filename="../meshes/arm.obj"/></geometry></visual>
    <collision><geometry><mesh filename="../meshes/arm.obj"/></geometry></collision>
  </link>
  <link name="tool"/>
  <joint name="turn" type="revolute">
    <parent link="base"/><child link="arm"/>
    <origin xyz="0 0 0.05"/><axis xyz="0 0 1"/>
    <limit lower="-3.0" upper="3.0" velocity="2.0" effort="10"/>
  </joint>
  <joint name="tilt" type="revolute">
    <parent link="arm"/><child link="tool"/>
    <origin xyz="0 0 0.2"/><axis xyz="0 1 0"/>
    <limit lower="-1.5" upper="1.5" velocity="2.0" effort="5"/>
  </joint>
</robot>
