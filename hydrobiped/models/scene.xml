<!--
The WABIAN-2R-like biped on a flat floor: load this file to simulate.
wabian.xml is the robot alone (also what Pinocchio reads).
-->
<mujoco model="wabian2r_like scene">
  <include file="wabian.xml"/>

  <statistic center="0 0 0.75" extent="1.6"/>

  <visual>
    <headlight diffuse="0.6 0.6 0.6" ambient="0.3 0.3 0.3" specular="0 0 0"/>
    <rgba haze="0.15 0.25 0.35 1"/>
    <global azimuth="135" elevation="-15"/>
  </visual>

  <asset>
    <texture type="skybox" builtin="gradient" rgb1="0.35 0.55 0.75" rgb2="0 0 0" width="512" height="3072"/>
    <texture type="2d" name="floor_checker" builtin="checker" mark="edge" rgb1="0.22 0.3 0.38"
             rgb2="0.14 0.2 0.28" markrgb="0.75 0.75 0.75" width="300" height="300"/>
    <material name="floor" texture="floor_checker" texuniform="true" texrepeat="4 4" reflectance="0.15"/>
  </asset>

  <worldbody>
    <light pos="0 0 3" dir="0 0 -1" directional="true"/>
    <geom name="floor" type="plane" size="0 0 0.05" material="floor"
          friction="1.0 0.005 0.0001"/>
  </worldbody>
</mujoco>
