<!--
WABIAN-2R-like biped for hydrobiped (MuJoCo MJCF, also read by Pinocchio).

Geometry and masses are the example-robot-data `human` model (74.7 kg,
about 1.76 m) scaled to WABIAN-2R's 1.48 m / 64 kg:
  length scale s_L = 1.48 / 1.76 = 0.84, mass scale s_M = 64 / 74.7 = 0.857,
  inertia scale s_M * s_L^2 = 0.605 (human frame is Y-up; mapped to Z-up:
  Ixx -> Ixx, Iyy_human -> Izz, Izz_human -> Iyy; products of inertia dropped,
  lateral COM offsets dropped so the robot is left/right symmetric).

Mass table (kg)                      human   robot
  pelvis                             10.65    9.13
  thigh (x2, incl. hip yaw/roll links) 9.22    7.90  (7.70 + 0.1 + 0.1)
  shank (x2, incl. ankle link)        3.60    3.09  (2.99 + 0.1)
  foot + toe (x2)                     0.90    0.77  (0.64 + 0.13)
  abdomen (incl. waist yaw link)     12.25   10.50  (10.40 + 0.1)
  thorax (+ clavicles)               12.28   10.39
  head                                5.03    4.31
  upper arm / forearm / hand (x2)     3.53    3.03  (1.54 + 1.10 + 0.386)
  total                              74.7    63.90

Segment lengths (m): pelvis origin (waist joint) to hip centre 0.084 down,
hip centres +-0.069 lateral; thigh 0.369; shank 0.370; ankle to sole 0.065;
foot: heel 0.065 behind the ankle, toe joint 0.13 in front, toe segment
0.055 (foot length 0.25). Standing height about 1.47 m.

Joint sign conventions (all revolute, angles in rad):
  hip_yaw      axis +z
  hip_roll     axis +x   (positive moves the foot towards +y, i.e. left)
  hip_pitch    axis -y   POSITIVE = FLEXION (thigh swings forward)
  knee         axis +y   positive = flexion (shank swings back)
  ankle_pitch  axis -y   positive = dorsiflexion (toe up)
  ankle_roll   axis +x
  toe          axis -y   positive = toe dorsiflexion (toe tip up relative
               to the sole); passive spring-damper, stiffness 40 Nm/rad
  waist_yaw    axis +z, waist_roll axis +x (trunk relative to pelvis)
Arms, head and thorax are rigid parts of the trunk.

Actuators: 12 position servos (hip yaw/roll, knee, ankle pitch/roll, waist)
with kp / kv / force limits below (armature = reflected motor inertia,
rotor inertia x gear ratio^2 of a harmonic-drive servo); the two hip pitch
joints have torque motors (`left_hip_pitch_motor`, `right_hip_pitch_motor`)
driven by a pluggable hip actuator in hydrobiped.walk.

Collision: only the foot spheres (contype 1) against the floor
(conaffinity 1); everything else has contype = conaffinity = 0.
Timestep 1 ms, implicitfast integrator (servo damping kv is implicit).
-->
<mujoco model="wabian2r_like">
  <compiler angle="radian" inertiafromgeom="false" autolimits="true"/>
  <option timestep="0.001" integrator="implicitfast" gravity="0 0 -9.81"/>
  <size memory="4M"/>

  <default>
    <geom contype="0" conaffinity="0" density="0" rgba="0.7 0.7 0.75 1"/>
    <joint damping="0.5" armature="0.1"/>
    <position ctrllimited="false"/>
    <default class="footc">
      <geom type="sphere" size="0.01" contype="1" conaffinity="0" condim="3"
            friction="1.0 0.005 0.0001" rgba="0.2 0.2 0.2 1"/>
    </default>
  </default>

  <worldbody>
    <light pos="0 0 3" dir="0 0 -1" directional="true"/>
    <geom name="floor" type="plane" size="0 0 0.05" contype="0" conaffinity="1"
          friction="1.0 0.005 0.0001" rgba="0.8 0.8 0.8 1"/>

    <body name="pelvis" pos="0 0 0.88">
      <freejoint name="root"/>
      <inertial pos="0.025 0 -0.021" mass="9.13" diaginertia="0.0543 0.0480 0.0598"/>
      <geom type="box" size="0.08 0.11 0.05" pos="0 0 -0.04"/>
      <site name="pelvis_site" pos="0 0 0"/>

      <!-- left leg -->
      <body name="left_hip_yaw_link" pos="0 0.069 -0.084">
        <joint name="left_hip_yaw" type="hinge" axis="0 0 1" range="-0.8 0.8"/>
        <inertial pos="0 0 0" mass="0.1" diaginertia="0.0002 0.0002 0.0002"/>
        <body name="left_hip_roll_link" pos="0 0 0">
          <joint name="left_hip_roll" type="hinge" axis="1 0 0" range="-0.5 0.8"/>
          <inertial pos="0 0 0" mass="0.1" diaginertia="0.0002 0.0002 0.0002"/>
          <body name="left_thigh" pos="0 0 0">
            <joint name="left_hip_pitch" type="hinge" axis="0 -1 0" range="-1.0 2.0" armature="0.02" damping="0.2"/>
            <inertial pos="-0.015 0 -0.158" mass="7.70" diaginertia="0.0906 0.0969 0.0242"/>
            <geom type="capsule" fromto="0 0 -0.03 0 0 -0.34" size="0.055"/>
            <body name="left_shank" pos="0 0 -0.369">
              <joint name="left_knee" type="hinge" axis="0 1 0" range="-0.05 2.4"/>
              <inertial pos="-0.018 0 -0.152" mass="2.99" diaginertia="0.0331 0.0331 0.00422"/>
              <geom type="capsule" fromto="0 0 -0.03 0 0 -0.34" size="0.04"/>
              <body name="left_ankle_link" pos="0 0 -0.370">
                <joint name="left_ankle_pitch" type="hinge" axis="0 -1 0" range="-1.0 1.0"/>
                <inertial pos="0 0 0" mass="0.1" diaginertia="0.0002 0.0002 0.0002"/>
                <body name="left_foot" pos="0 0 0">
                  <joint name="left_ankle_roll" type="hinge" axis="1 0 0" range="-0.6 0.6"/>
                  <inertial pos="0.035 0 -0.045" mass="0.64" diaginertia="0.0004 0.0018 0.0019"/>
                  <geom type="box" size="0.0975 0.05 0.012" pos="0.0325 0 -0.048"/>
                  <geom class="footc" name="left_heel_l" pos="-0.055 0.045 -0.055"/>
                  <geom class="footc" name="left_heel_r" pos="-0.055 -0.045 -0.055"/>
                  <geom class="footc" name="left_ball_l" pos="0.12 0.045 -0.055"/>
                  <geom class="footc" name="left_ball_r" pos="0.12 -0.045 -0.055"/>
                  <site name="left_sole" pos="0 0 -0.065"/>
                  <site name="left_heel" pos="-0.055 0 -0.055"/>
                  <site name="left_toe_axis" pos="0.13 0 -0.055"/>
                  <body name="left_toe_link" pos="0.13 0 -0.055">
                    <joint name="left_toe" type="hinge" axis="0 -1 0" range="-0.2 0.9"
                           stiffness="40" damping="0.5" armature="0.001"/>
                    <inertial pos="0.025 0 0" mass="0.13" diaginertia="0.00005 0.00003 0.00007"/>
                    <geom type="box" size="0.0275 0.05 0.008" pos="0.0275 0 0"/>
                    <geom class="footc" name="left_toe_l" pos="0.045 0.045 0"/>
                    <geom class="footc" name="left_toe_r" pos="0.045 -0.045 0"/>
                  </body>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>

      <!-- right leg -->
      <body name="right_hip_yaw_link" pos="0 -0.069 -0.084">
        <joint name="right_hip_yaw" type="hinge" axis="0 0 1" range="-0.8 0.8"/>
        <inertial pos="0 0 0" mass="0.1" diaginertia="0.0002 0.0002 0.0002"/>
        <body name="right_hip_roll_link" pos="0 0 0">
          <joint name="right_hip_roll" type="hinge" axis="1 0 0" range="-0.8 0.5"/>
          <inertial pos="0 0 0" mass="0.1" diaginertia="0.0002 0.0002 0.0002"/>
          <body name="right_thigh" pos="0 0 0">
            <joint name="right_hip_pitch" type="hinge" axis="0 -1 0" range="-1.0 2.0" armature="0.02" damping="0.2"/>
            <inertial pos="-0.015 0 -0.158" mass="7.70" diaginertia="0.0906 0.0969 0.0242"/>
            <geom type="capsule" fromto="0 0 -0.03 0 0 -0.34" size="0.055"/>
            <body name="right_shank" pos="0 0 -0.369">
              <joint name="right_knee" type="hinge" axis="0 1 0" range="-0.05 2.4"/>
              <inertial pos="-0.018 0 -0.152" mass="2.99" diaginertia="0.0331 0.0331 0.00422"/>
              <geom type="capsule" fromto="0 0 -0.03 0 0 -0.34" size="0.04"/>
              <body name="right_ankle_link" pos="0 0 -0.370">
                <joint name="right_ankle_pitch" type="hinge" axis="0 -1 0" range="-1.0 1.0"/>
                <inertial pos="0 0 0" mass="0.1" diaginertia="0.0002 0.0002 0.0002"/>
                <body name="right_foot" pos="0 0 0">
                  <joint name="right_ankle_roll" type="hinge" axis="1 0 0" range="-0.6 0.6"/>
                  <inertial pos="0.035 0 -0.045" mass="0.64" diaginertia="0.0004 0.0018 0.0019"/>
                  <geom type="box" size="0.0975 0.05 0.012" pos="0.0325 0 -0.048"/>
                  <geom class="footc" name="right_heel_l" pos="-0.055 0.045 -0.055"/>
                  <geom class="footc" name="right_heel_r" pos="-0.055 -0.045 -0.055"/>
                  <geom class="footc" name="right_ball_l" pos="0.12 0.045 -0.055"/>
                  <geom class="footc" name="right_ball_r" pos="0.12 -0.045 -0.055"/>
                  <site name="right_sole" pos="0 0 -0.065"/>
                  <site name="right_heel" pos="-0.055 0 -0.055"/>
                  <site name="right_toe_axis" pos="0.13 0 -0.055"/>
                  <body name="right_toe_link" pos="0.13 0 -0.055">
                    <joint name="right_toe" type="hinge" axis="0 -1 0" range="-0.2 0.9"
                           stiffness="40" damping="0.5" armature="0.001"/>
                    <inertial pos="0.025 0 0" mass="0.13" diaginertia="0.00005 0.00003 0.00007"/>
                    <geom type="box" size="0.0275 0.05 0.008" pos="0.0275 0 0"/>
                    <geom class="footc" name="right_toe_l" pos="0.045 0.045 0"/>
                    <geom class="footc" name="right_toe_r" pos="0.045 -0.045 0"/>
                  </body>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>

      <!-- waist (2 DoF) and rigid upper body -->
      <body name="waist_yaw_link" pos="0 0 0">
        <joint name="waist_yaw" type="hinge" axis="0 0 1" range="-0.6 0.6"/>
        <inertial pos="0 0 0.02" mass="0.1" diaginertia="0.0002 0.0002 0.0002"/>
        <body name="trunk" pos="0 0 0">
          <joint name="waist_roll" type="hinge" axis="1 0 0" range="-0.4 0.4"/>
          <inertial pos="-0.007 0 0.084" mass="10.40" diaginertia="0.0268 0.0288 0.0230"/>
          <geom type="box" size="0.08 0.11 0.09" pos="0 0 0.095"/>
          <site name="trunk_site" pos="0 0 0.187"/>
          <body name="thorax" pos="0 0 0.187">
            <inertial pos="-0.008 0 0.107" mass="10.39" diaginertia="0.0331 0.0355 0.0283"/>
            <geom type="box" size="0.09 0.14 0.105" pos="0 0 0.105"/>
            <body name="head" pos="0 0 0.21">
              <inertial pos="-0.013 0 0.110" mass="4.31" diaginertia="0.0163 0.0184 0.0106"/>
              <geom type="sphere" size="0.09" pos="0 0 0.10"/>
            </body>
            <body name="left_upper_arm" pos="0.007 0.176 0.085">
              <inertial pos="0.004 0 -0.105" mass="1.54" diaginertia="0.00795 0.00847 0.00162"/>
              <geom type="capsule" fromto="0 0 0 0 0 -0.22" size="0.035"/>
              <body name="left_forearm" pos="0 0 -0.232">
                <inertial pos="0.003 0 -0.101" mass="1.10" diaginertia="0.00499 0.00464 0.00077"/>
                <geom type="capsule" fromto="0 0 0 0 0 -0.23" size="0.03"/>
                <body name="left_hand" pos="0 0 -0.241">
                  <inertial pos="0.013 0 -0.129" mass="0.386" diaginertia="0.00338 0.00284 0.00131"/>
                  <geom type="sphere" size="0.035" pos="0 0 -0.05"/>
                </body>
              </body>
            </body>
            <body name="right_upper_arm" pos="0.007 -0.176 0.085">
              <inertial pos="0.004 0 -0.105" mass="1.54" diaginertia="0.00795 0.00847 0.00162"/>
              <geom type="capsule" fromto="0 0 0 0 0 -0.22" size="0.035"/>
              <body name="right_forearm" pos="0 0 -0.232">
                <inertial pos="0.003 0 -0.101" mass="1.10" diaginertia="0.00499 0.00464 0.00077"/>
                <geom type="capsule" fromto="0 0 0 0 0 -0.23" size="0.03"/>
                <body name="right_hand" pos="0 0 -0.241">
                  <inertial pos="0.013 0 -0.129" mass="0.386" diaginertia="0.00338 0.00284 0.00131"/>
                  <geom type="sphere" size="0.035" pos="0 0 -0.05"/>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>

  <actuator>
    <!-- electric position servos: kp [Nm/rad], kv [Nm s/rad], forcerange [Nm] -->
    <position name="left_hip_yaw_servo"     joint="left_hip_yaw"     kp="1500" kv="30" forcerange="-150 150"/>
    <position name="left_hip_roll_servo"    joint="left_hip_roll"    kp="4000" kv="60" forcerange="-300 300"/>
    <position name="left_knee_servo"        joint="left_knee"        kp="4000" kv="60" forcerange="-300 300"/>
    <position name="left_ankle_pitch_servo" joint="left_ankle_pitch" kp="4000" kv="60" forcerange="-250 250"/>
    <position name="left_ankle_roll_servo"  joint="left_ankle_roll"  kp="4000" kv="60" forcerange="-250 250"/>
    <position name="right_hip_yaw_servo"    joint="right_hip_yaw"    kp="1500" kv="30" forcerange="-150 150"/>
    <position name="right_hip_roll_servo"   joint="right_hip_roll"   kp="4000" kv="60" forcerange="-300 300"/>
    <position name="right_knee_servo"       joint="right_knee"       kp="4000" kv="60" forcerange="-300 300"/>
    <position name="right_ankle_pitch_servo" joint="right_ankle_pitch" kp="4000" kv="60" forcerange="-250 250"/>
    <position name="right_ankle_roll_servo" joint="right_ankle_roll" kp="4000" kv="60" forcerange="-250 250"/>
    <position name="waist_yaw_servo"        joint="waist_yaw"        kp="2000" kv="40" forcerange="-200 200"/>
    <position name="waist_roll_servo"       joint="waist_roll"       kp="2000" kv="40" forcerange="-200 200"/>
    <!-- hip pitch: torque input from the pluggable hip actuator [Nm] -->
    <motor name="left_hip_pitch_motor"  joint="left_hip_pitch"  gear="1" ctrlrange="-400 400"/>
    <motor name="right_hip_pitch_motor" joint="right_hip_pitch" gear="1" ctrlrange="-400 400"/>
  </actuator>
</mujoco>
