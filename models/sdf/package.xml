<?xml version="1.0"?>
<package format="2">
  <name>grop_drake</name>
  <version>0.1.0</version>
  <description>Models for grop_drake: UR5e on a Segway RMP 110, Robotiq 2F-140 (lumped), banquet and loading tables, chairs, seated people, objects.</description>
  <maintainer email="dev@grop-drake.local">grop_drake developers</maintainer>
  <license>BSD-3-Clause</license>
</package>
