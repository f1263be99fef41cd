<!-- A two-link arm for hydrobiped.attach: a servoed shoulder and a hydraulic
     elbow (the reference bench's circuit and four-bar), declared below in
     <custom>.  Used by scripts/example_attach.py and tests/test_attach.py. -->
<mujoco model="hydraulic_arm">
  <compiler angle="radian"/>
  <option timestep="0.001" integrator="implicitfast"/>
  <default>
    <joint damping="0.5" armature="0.01"/>
    <geom type="capsule" size="0.03" rgba="0.6 0.6 0.7 1" contype="0" conaffinity="0"/>
  </default>
  <worldbody>
    <light pos="0 -1 2" dir="0 1 -1"/>
    <geom name="base" type="box" size="0.08 0.08 0.05" pos="0 0 1.0" rgba="0.3 0.3 0.3 1"/>
    <body name="upper_arm" pos="0 0 1.0">
      <joint name="shoulder" type="hinge" axis="0 1 0" range="-1.5 1.5"/>
      <geom fromto="0 0 0 0.3 0 0"/>
      <inertial pos="0.15 0 0" mass="2.0" diaginertia="0.002 0.016 0.016"/>
      <body name="forearm" pos="0.3 0 0">
        <joint name="elbow" type="hinge" axis="0 -1 0" range="-1.0 0.75"/>
        <geom fromto="0 0 0 0.3 0 0"/>
        <geom name="payload" type="sphere" size="0.05" pos="0.3 0 0" rgba="0.8 0.4 0.2 1"/>
        <inertial pos="0.22 0 0" mass="3.0" diaginertia="0.003 0.03 0.03"/>
      </body>
    </body>
  </worldbody>
  <actuator>
    <position name="shoulder_servo" joint="shoulder" kp="400" kv="20"/>
    <motor name="elbow_motor" joint="elbow" gear="1"/>
  </actuator>
  <custom>
    <text name="hydrobiped:elbow" data="circuit=robot_hip controller=proposed"/>
  </custom>
</mujoco>
