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

Files: this file is the robot alone (MuJoCo and Pinocchio read it);
models/scene.xml includes it and adds the floor, light and sky. Simulate
scene.xml; build kinematics from this file.

Geom classes (Menagerie convention): `visual` geoms are drawn (group 2) and
never collide; `collision` geoms (group 3) carry the contacts:
  - `sole`: four spheres (r 10 mm) under each foot, two under each toe, the
    only geoms that touch the floor while walking (contype 1, conaffinity 0);
  - `leg`: thigh and shank volumes: they collide with the floor, the other
    leg and the upper body (contype 3, conaffinity 2);
  - `foot`: foot and toe volumes: they collide with the other leg and the
    upper body (contype 2, conaffinity 2), not with the floor: their
    undersides sit 2-5 mm above the sole spheres' and would touch it when
    the spheres sink in under load, so the sole spheres alone stay the
    foot's floor contact;
  - `body`: pelvis, trunk, thorax, head: the floor and the legs (contype 1,
    conaffinity 2); the pelvis / thigh pair is excluded in <contact> (the
    thigh's top sits in the pelvis block); within one leg no two volumes
    meet inside the joint ranges (MuJoCo filters parent/child pairs);
  - `arm`: the arms reach the floor only (contype 1, conaffinity 0): in the
    20-step walk the hand passes 1.8 mm from the thigh.
The floor (scene.xml) has contype = conaffinity = 1.

Sensors (names say what they measure): pelvis IMU at site `imu`
(imu_quat, imu_gyro, imu_accel); normal contact force under each foot and
toe (touch sensors `<side>_foot_touch`, `<side>_toe_touch`, N); every hinge
joint's angle `<joint>_pos` (rad) and rate `<joint>_vel` (rad/s).

Keyframe `home`: the walk's start posture (hip pitch 0.0341, knee 0.0698,
ankle pitch 0.0357 rad), pelvis 0.8876 m, soles on the floor. The position
servos hold it (their ctrl = the joint angles); the hip pitch motors are
torque inputs and need a controller to hold the trunk (the walk's hip
actuator, or a PD). Start from `home`, not qpos0: at qpos0 (straight legs,
pelvis at the body position 0.88 m) the soles are 8 mm in the floor. Raising
the body position would move qpos0 and with it MuJoCo's constants computed
there (body_invweight0, in the last bits), and the walk would no longer be
bit-identical to the results measured with this model.

Control limits: every actuator is ctrllimited. Position servos: set-point
within the joint range (inheritrange). Hip pitch motors: +-600 Nm, above
what the hydraulic hip can push: 21 MPa (pump relief) on the 25 mm cap at
the four-bar's largest lever (40.1 mm) is 413 Nm; the walk uses < 125 Nm.
Timestep 1 ms, implicitfast integrator (servo damping kv is implicit).
-->
<mujoco model="wabian2r_like">
  <compiler angle="radian" inertiafromgeom="false" autolimits="true"/>
  <option timestep="0.001" integrator="implicitfast" gravity="0 0 -9.81"/>
  <size memory="4M"/>

  <default>
    <default class="wabian">
      <joint type="hinge" damping="0.5" armature="0.1"/>
      <geom density="0"/>
      <site group="4" size="0.01" rgba="0.9 0.5 0.1 0.5"/>
      <position inheritrange="1"/>
      <default class="visual">
        <geom contype="0" conaffinity="0" group="2" material="shell"/>
      </default>
      <default class="collision">
        <geom group="3" material="collision" friction="1.0 0.005 0.0001"/>
        <default class="body">
          <geom contype="1" conaffinity="2"/>
        </default>
        <default class="arm">
          <geom contype="1" conaffinity="0"/>
        </default>
        <default class="leg">
          <geom contype="3" conaffinity="2"/>
        </default>
        <default class="foot">
          <geom contype="2" conaffinity="2"/>
        </default>
        <default class="sole">
          <geom type="sphere" size="0.01" contype="1" conaffinity="0" condim="3"/>
        </default>
      </default>
      <default class="touch">
        <site type="box"/>
      </default>
    </default>
  </default>

  <asset>
    <material name="shell" rgba="0.72 0.74 0.78 1" specular="0.3" shininess="0.4"/>
    <material name="limb" rgba="0.62 0.66 0.72 1" specular="0.3" shininess="0.4"/>
    <material name="joint" rgba="0.25 0.28 0.33 1" specular="0.5" shininess="0.6"/>
    <material name="foot" rgba="0.18 0.19 0.21 1"/>
    <material name="accent" rgba="0.15 0.35 0.65 1" specular="0.4" shininess="0.5"/>
    <material name="collision" rgba="0.85 0.3 0.2 0.35"/>
  </asset>

  <worldbody>
    <body name="pelvis" pos="0 0 0.88" childclass="wabian">
      <freejoint name="root"/>
      <inertial pos="0.025 0 -0.021" mass="9.13" diaginertia="0.0543 0.0480 0.0598"/>
      <geom class="visual" type="box" size="0.08 0.11 0.05" pos="0 0 -0.04" material="accent"/>
      <geom class="body" name="pelvis_collision" type="box" size="0.08 0.11 0.05" pos="0 0 -0.04"/>
      <site name="pelvis_site" pos="0 0 0"/>
      <site name="imu" pos="0 0 0"/>

      <!-- left leg -->
      <body name="left_hip_yaw_link" pos="0 0.069 -0.084">
        <joint name="left_hip_yaw" axis="0 0 1" range="-0.8 0.8"/>
        <inertial pos="0 0 0" mass="0.1" diaginertia="0.0002 0.0002 0.0002"/>
        <body name="left_hip_roll_link">
          <joint name="left_hip_roll" axis="1 0 0" range="-0.5 0.8"/>
          <inertial pos="0 0 0" mass="0.1" diaginertia="0.0002 0.0002 0.0002"/>
          <body name="left_thigh">
            <joint name="left_hip_pitch" axis="0 -1 0" range="-1.0 2.0" armature="0.02" damping="0.2"/>
            <inertial pos="-0.015 0 -0.158" mass="7.70" diaginertia="0.0906 0.0969 0.0242"/>
            <geom class="visual" type="sphere" size="0.06" material="joint"/>
            <geom class="visual" type="capsule" fromto="0 0 -0.03 0 0 -0.34" size="0.055" material="limb"/>
            <geom class="leg" name="left_thigh_collision" type="capsule" fromto="0 0 -0.03 0 0 -0.34" size="0.055"/>
            <body name="left_shank" pos="0 0 -0.369">
              <joint name="left_knee" axis="0 1 0" range="-0.05 2.4"/>
              <inertial pos="-0.018 0 -0.152" mass="2.99" diaginertia="0.0331 0.0331 0.00422"/>
              <geom class="visual" type="sphere" size="0.05" material="joint"/>
              <geom class="visual" type="capsule" fromto="0 0 -0.03 0 0 -0.34" size="0.04" material="limb"/>
              <geom class="leg" name="left_shank_collision" type="capsule" fromto="0 0 -0.03 0 0 -0.34" size="0.04"/>
              <body name="left_ankle_link" pos="0 0 -0.370">
                <joint name="left_ankle_pitch" axis="0 -1 0" range="-1.0 1.0"/>
                <inertial pos="0 0 0" mass="0.1" diaginertia="0.0002 0.0002 0.0002"/>
                <body name="left_foot">
                  <joint name="left_ankle_roll" axis="1 0 0" range="-0.6 0.6"/>
                  <inertial pos="0.035 0 -0.045" mass="0.64" diaginertia="0.0004 0.0018 0.0019"/>
                  <geom class="visual" type="sphere" size="0.035" material="joint"/>
                  <geom class="visual" type="box" size="0.0975 0.05 0.012" pos="0.0325 0 -0.048" material="foot"/>
                  <geom class="foot" name="left_foot_collision" type="box" size="0.0975 0.05 0.012" pos="0.0325 0 -0.048"/>
                  <geom class="sole" name="left_heel_l" pos="-0.055 0.045 -0.055"/>
                  <geom class="sole" name="left_heel_r" pos="-0.055 -0.045 -0.055"/>
                  <geom class="sole" name="left_ball_l" pos="0.12 0.045 -0.055"/>
                  <geom class="sole" name="left_ball_r" pos="0.12 -0.045 -0.055"/>
                  <site name="left_sole" pos="0 0 -0.065"/>
                  <site name="left_heel" pos="-0.055 0 -0.055"/>
                  <site name="left_toe_axis" pos="0.13 0 -0.055"/>
                  <site name="left_foot_touch_zone" class="touch" pos="0.0325 0 -0.055" size="0.1025 0.06 0.02"/>
                  <body name="left_toe_link" pos="0.13 0 -0.055">
                    <joint name="left_toe" axis="0 -1 0" range="-0.2 0.9"
                           stiffness="40" damping="0.5" armature="0.001"/>
                    <inertial pos="0.025 0 0" mass="0.13" diaginertia="0.00005 0.00003 0.00007"/>
                    <geom class="visual" type="box" size="0.0275 0.05 0.008" pos="0.0275 0 0" material="foot"/>
                    <geom class="foot" name="left_toe_collision" type="box" size="0.0275 0.05 0.008" pos="0.0275 0 0"/>
                    <geom class="sole" name="left_toe_l" pos="0.045 0.045 0"/>
                    <geom class="sole" name="left_toe_r" pos="0.045 -0.045 0"/>
                    <site name="left_toe_touch_zone" class="touch" pos="0.0275 0 -0.005" size="0.03 0.06 0.02"/>
                  </body>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>

      <!-- right leg -->
      <body name="right_hip_yaw_link" pos="0 -0.069 -0.084">
        <joint name="right_hip_yaw" axis="0 0 1" range="-0.8 0.8"/>
        <inertial pos="0 0 0" mass="0.1" diaginertia="0.0002 0.0002 0.0002"/>
        <body name="right_hip_roll_link">
          <joint name="right_hip_roll" axis="1 0 0" range="-0.8 0.5"/>
          <inertial pos="0 0 0" mass="0.1" diaginertia="0.0002 0.0002 0.0002"/>
          <body name="right_thigh">
            <joint name="right_hip_pitch" axis="0 -1 0" range="-1.0 2.0" armature="0.02" damping="0.2"/>
            <inertial pos="-0.015 0 -0.158" mass="7.70" diaginertia="0.0906 0.0969 0.0242"/>
            <geom class="visual" type="sphere" size="0.06" material="joint"/>
            <geom class="visual" type="capsule" fromto="0 0 -0.03 0 0 -0.34" size="0.055" material="limb"/>
            <geom class="leg" name="right_thigh_collision" type="capsule" fromto="0 0 -0.03 0 0 -0.34" size="0.055"/>
            <body name="right_shank" pos="0 0 -0.369">
              <joint name="right_knee" axis="0 1 0" range="-0.05 2.4"/>
              <inertial pos="-0.018 0 -0.152" mass="2.99" diaginertia="0.0331 0.0331 0.00422"/>
              <geom class="visual" type="sphere" size="0.05" material="joint"/>
              <geom class="visual" type="capsule" fromto="0 0 -0.03 0 0 -0.34" size="0.04" material="limb"/>
              <geom class="leg" name="right_shank_collision" type="capsule" fromto="0 0 -0.03 0 0 -0.34" size="0.04"/>
              <body name="right_ankle_link" pos="0 0 -0.370">
                <joint name="right_ankle_pitch" axis="0 -1 0" range="-1.0 1.0"/>
                <inertial pos="0 0 0" mass="0.1" diaginertia="0.0002 0.0002 0.0002"/>
                <body name="right_foot">
                  <joint name="right_ankle_roll" axis="1 0 0" range="-0.6 0.6"/>
                  <inertial pos="0.035 0 -0.045" mass="0.64" diaginertia="0.0004 0.0018 0.0019"/>
                  <geom class="visual" type="sphere" size="0.035" material="joint"/>
                  <geom class="visual" type="box" size="0.0975 0.05 0.012" pos="0.0325 0 -0.048" material="foot"/>
                  <geom class="foot" name="right_foot_collision" type="box" size="0.0975 0.05 0.012" pos="0.0325 0 -0.048"/>
                  <geom class="sole" name="right_heel_l" pos="-0.055 0.045 -0.055"/>
                  <geom class="sole" name="right_heel_r" pos="-0.055 -0.045 -0.055"/>
                  <geom class="sole" name="right_ball_l" pos="0.12 0.045 -0.055"/>
                  <geom class="sole" name="right_ball_r" pos="0.12 -0.045 -0.055"/>
                  <site name="right_sole" pos="0 0 -0.065"/>
                  <site name="right_heel" pos="-0.055 0 -0.055"/>
                  <site name="right_toe_axis" pos="0.13 0 -0.055"/>
                  <site name="right_foot_touch_zone" class="touch" pos="0.0325 0 -0.055" size="0.1025 0.06 0.02"/>
                  <body name="right_toe_link" pos="0.13 0 -0.055">
                    <joint name="right_toe" axis="0 -1 0" range="-0.2 0.9"
                           stiffness="40" damping="0.5" armature="0.001"/>
                    <inertial pos="0.025 0 0" mass="0.13" diaginertia="0.00005 0.00003 0.00007"/>
                    <geom class="visual" type="box" size="0.0275 0.05 0.008" pos="0.0275 0 0" material="foot"/>
                    <geom class="foot" name="right_toe_collision" type="box" size="0.0275 0.05 0.008" pos="0.0275 0 0"/>
                    <geom class="sole" name="right_toe_l" pos="0.045 0.045 0"/>
                    <geom class="sole" name="right_toe_r" pos="0.045 -0.045 0"/>
                    <site name="right_toe_touch_zone" class="touch" pos="0.0275 0 -0.005" size="0.03 0.06 0.02"/>
                  </body>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>

      <!-- waist (2 DoF) and rigid upper body -->
      <body name="waist_yaw_link">
        <joint name="waist_yaw" axis="0 0 1" range="-0.6 0.6"/>
        <inertial pos="0 0 0.02" mass="0.1" diaginertia="0.0002 0.0002 0.0002"/>
        <body name="trunk">
          <joint name="waist_roll" axis="1 0 0" range="-0.4 0.4"/>
          <inertial pos="-0.007 0 0.084" mass="10.40" diaginertia="0.0268 0.0288 0.0230"/>
          <geom class="visual" type="box" size="0.08 0.11 0.09" pos="0 0 0.095"/>
          <geom class="body" name="trunk_collision" type="box" size="0.08 0.11 0.09" pos="0 0 0.095"/>
          <site name="trunk_site" pos="0 0 0.187"/>
          <body name="thorax" pos="0 0 0.187">
            <inertial pos="-0.008 0 0.107" mass="10.39" diaginertia="0.0331 0.0355 0.0283"/>
            <geom class="visual" type="box" size="0.09 0.14 0.105" pos="0 0 0.105" material="accent"/>
            <geom class="body" name="thorax_collision" type="box" size="0.09 0.14 0.105" pos="0 0 0.105"/>
            <body name="head" pos="0 0 0.21">
              <inertial pos="-0.013 0 0.110" mass="4.31" diaginertia="0.0163 0.0184 0.0106"/>
              <geom class="visual" type="sphere" size="0.09" pos="0 0 0.10"/>
              <geom class="body" name="head_collision" type="sphere" size="0.09" pos="0 0 0.10"/>
            </body>
            <body name="left_upper_arm" pos="0.007 0.176 0.085">
              <inertial pos="0.004 0 -0.105" mass="1.54" diaginertia="0.00795 0.00847 0.00162"/>
              <geom class="visual" type="capsule" fromto="0 0 0 0 0 -0.22" size="0.035" material="limb"/>
              <geom class="arm" type="capsule" fromto="0 0 0 0 0 -0.22" size="0.035"/>
              <body name="left_forearm" pos="0 0 -0.232">
                <inertial pos="0.003 0 -0.101" mass="1.10" diaginertia="0.00499 0.00464 0.00077"/>
                <geom class="visual" type="capsule" fromto="0 0 0 0 0 -0.23" size="0.03" material="limb"/>
                <geom class="arm" type="capsule" fromto="0 0 0 0 0 -0.23" size="0.03"/>
                <body name="left_hand" pos="0 0 -0.241">
                  <inertial pos="0.013 0 -0.129" mass="0.386" diaginertia="0.00338 0.00284 0.00131"/>
                  <geom class="visual" type="sphere" size="0.035" pos="0 0 -0.05" material="joint"/>
                  <geom class="arm" type="sphere" size="0.035" pos="0 0 -0.05"/>
                </body>
              </body>
            </body>
            <body name="right_upper_arm" pos="0.007 -0.176 0.085">
              <inertial pos="0.004 0 -0.105" mass="1.54" diaginertia="0.00795 0.00847 0.00162"/>
              <geom class="visual" type="capsule" fromto="0 0 0 0 0 -0.22" size="0.035" material="limb"/>
              <geom class="arm" type="capsule" fromto="0 0 0 0 0 -0.22" size="0.035"/>
              <body name="right_forearm" pos="0 0 -0.232">
                <inertial pos="0.003 0 -0.101" mass="1.10" diaginertia="0.00499 0.00464 0.00077"/>
                <geom class="visual" type="capsule" fromto="0 0 0 0 0 -0.23" size="0.03" material="limb"/>
                <geom class="arm" type="capsule" fromto="0 0 0 0 0 -0.23" size="0.03"/>
                <body name="right_hand" pos="0 0 -0.241">
                  <inertial pos="0.013 0 -0.129" mass="0.386" diaginertia="0.00338 0.00284 0.00131"/>
                  <geom class="visual" type="sphere" size="0.035" pos="0 0 -0.05" material="joint"/>
                  <geom class="arm" type="sphere" size="0.035" pos="0 0 -0.05"/>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>

  <contact>
    <!-- the thighs hang from the pelvis through the massless hip yaw / roll
         links, so MuJoCo's parent/child filter does not cover the pair; the
         thigh's top overlaps the pelvis block in every pose -->
    <exclude body1="pelvis" body2="left_thigh"/>
    <exclude body1="pelvis" body2="right_thigh"/>
  </contact>

  <actuator>
    <!-- electric position servos: kp [Nm/rad], kv [Nm s/rad], forcerange [Nm];
         ctrl is the angle set-point, limited to the joint range -->
    <position class="wabian" name="left_hip_yaw_servo"      joint="left_hip_yaw"      kp="1500" kv="30" forcerange="-150 150"/>
    <position class="wabian" name="left_hip_roll_servo"     joint="left_hip_roll"     kp="4000" kv="60" forcerange="-300 300"/>
    <position class="wabian" name="left_knee_servo"         joint="left_knee"         kp="4000" kv="60" forcerange="-300 300"/>
    <position class="wabian" name="left_ankle_pitch_servo"  joint="left_ankle_pitch"  kp="4000" kv="60" forcerange="-250 250"/>
    <position class="wabian" name="left_ankle_roll_servo"   joint="left_ankle_roll"   kp="4000" kv="60" forcerange="-250 250"/>
    <position class="wabian" name="right_hip_yaw_servo"     joint="right_hip_yaw"     kp="1500" kv="30" forcerange="-150 150"/>
    <position class="wabian" name="right_hip_roll_servo"    joint="right_hip_roll"    kp="4000" kv="60" forcerange="-300 300"/>
    <position class="wabian" name="right_knee_servo"        joint="right_knee"        kp="4000" kv="60" forcerange="-300 300"/>
    <position class="wabian" name="right_ankle_pitch_servo" joint="right_ankle_pitch" kp="4000" kv="60" forcerange="-250 250"/>
    <position class="wabian" name="right_ankle_roll_servo"  joint="right_ankle_roll"  kp="4000" kv="60" forcerange="-250 250"/>
    <position class="wabian" name="waist_yaw_servo"         joint="waist_yaw"         kp="2000" kv="40" forcerange="-200 200"/>
    <position class="wabian" name="waist_roll_servo"        joint="waist_roll"        kp="2000" kv="40" forcerange="-200 200"/>
    <!-- hip pitch: torque input from the pluggable hip actuator [Nm] -->
    <motor class="wabian" name="left_hip_pitch_motor"  joint="left_hip_pitch"  gear="1" ctrlrange="-600 600"/>
    <motor class="wabian" name="right_hip_pitch_motor" joint="right_hip_pitch" gear="1" ctrlrange="-600 600"/>
  </actuator>

  <sensor>
    <!-- pelvis IMU -->
    <framequat name="imu_quat" objtype="site" objname="imu"/>
    <gyro name="imu_gyro" site="imu"/>
    <accelerometer name="imu_accel" site="imu"/>
    <!-- normal contact force under the feet [N] -->
    <touch name="left_foot_touch" site="left_foot_touch_zone"/>
    <touch name="left_toe_touch" site="left_toe_touch_zone"/>
    <touch name="right_foot_touch" site="right_foot_touch_zone"/>
    <touch name="right_toe_touch" site="right_toe_touch_zone"/>
    <!-- joint angles [rad] and rates [rad/s] -->
    <jointpos name="left_hip_yaw_pos" joint="left_hip_yaw"/>
    <jointpos name="left_hip_roll_pos" joint="left_hip_roll"/>
    <jointpos name="left_hip_pitch_pos" joint="left_hip_pitch"/>
    <jointpos name="left_knee_pos" joint="left_knee"/>
    <jointpos name="left_ankle_pitch_pos" joint="left_ankle_pitch"/>
    <jointpos name="left_ankle_roll_pos" joint="left_ankle_roll"/>
    <jointpos name="left_toe_pos" joint="left_toe"/>
    <jointpos name="right_hip_yaw_pos" joint="right_hip_yaw"/>
    <jointpos name="right_hip_roll_pos" joint="right_hip_roll"/>
    <jointpos name="right_hip_pitch_pos" joint="right_hip_pitch"/>
    <jointpos name="right_knee_pos" joint="right_knee"/>
    <jointpos name="right_ankle_pitch_pos" joint="right_ankle_pitch"/>
    <jointpos name="right_ankle_roll_pos" joint="right_ankle_roll"/>
    <jointpos name="right_toe_pos" joint="right_toe"/>
    <jointpos name="waist_yaw_pos" joint="waist_yaw"/>
    <jointpos name="waist_roll_pos" joint="waist_roll"/>
    <jointvel name="left_hip_yaw_vel" joint="left_hip_yaw"/>
    <jointvel name="left_hip_roll_vel" joint="left_hip_roll"/>
    <jointvel name="left_hip_pitch_vel" joint="left_hip_pitch"/>
    <jointvel name="left_knee_vel" joint="left_knee"/>
    <jointvel name="left_ankle_pitch_vel" joint="left_ankle_pitch"/>
    <jointvel name="left_ankle_roll_vel" joint="left_ankle_roll"/>
    <jointvel name="left_toe_vel" joint="left_toe"/>
    <jointvel name="right_hip_yaw_vel" joint="right_hip_yaw"/>
    <jointvel name="right_hip_roll_vel" joint="right_hip_roll"/>
    <jointvel name="right_hip_pitch_vel" joint="right_hip_pitch"/>
    <jointvel name="right_knee_vel" joint="right_knee"/>
    <jointvel name="right_ankle_pitch_vel" joint="right_ankle_pitch"/>
    <jointvel name="right_ankle_roll_vel" joint="right_ankle_roll"/>
    <jointvel name="right_toe_vel" joint="right_toe"/>
    <jointvel name="waist_yaw_vel" joint="waist_yaw"/>
    <jointvel name="waist_roll_vel" joint="waist_roll"/>
  </sensor>

  <keyframe>
    <!-- the walk's start posture, soles on the floor; ctrl: servo set-points
         = the joint angles, hip pitch torques 0 (they need a controller) -->
    <key name="home"
         qpos="0 0 0.88755 1 0 0 0  0 0 0.0341 0.0698 0.0357 0 0  0 0 0.0341 0.0698 0.0357 0 0  0 0"
         ctrl="0 0 0.0698 0.0357 0  0 0 0.0698 0.0357 0  0 0  0 0"/>
  </keyframe>
</mujoco>
