<!--
  pushlab biped: a 12-DoF humanoid lower body with a heavy rigid trunk, built from primitives.
  Per leg: hip yaw (z), hip roll (x), hip pitch (y), knee (y), ankle pitch (y), ankle roll (x).
  The three hip axes meet at the hip point and the two ankle axes at the ankle point, so the
  leg is the paper's two-link manipulator (thigh = shank = 0.30 m) and has closed-form IK.
  Frames: x forward, y left, z up. All leg joint angles are zero with the legs straight.
  Joints are driven by servos whose stiffness (kp) and damping (kv) the controller sets per joint
  at run time, plus a feed-forward torque motor; `actuatorfrcrange` clamps their sum to the
  joint's torque limit. The servos are `intvelocity` actuators: the set point (the activation) is
  set to q_des at each control tick and integrates qd_des in between (a first-order hold, as a
  servo drive does with position and velocity set points), so the set point never steps.
  Collision classes: contype/conaffinity 1 = floor and soles; 2 = the pushing ball and what it can hit
  (the trunk's bumper around the torso, the pelvis, the head; the torso box carries mass but collides
  with nothing); 4 = the legs against each other (thighs and shanks, and the soles, whose
  conaffinity is 1 + 4: a cross-over step cannot pass one leg through the other; MuJoCo never
  collides a body with its parent, and a shank's own sole is excluded below).
-->
<mujoco model="pushlab_biped">
  <compiler angle="degree" autolimits="true"/>
  <option timestep="0.001" integrator="implicitfast" gravity="0 0 -9.81"/>

  <default>
    <joint armature="0.05" damping="0.5" frictionloss="0.0"/>
    <geom contype="0" conaffinity="0" rgba="0.7 0.7 0.75 1"/>
    <intvelocity kp="400" kv="10"/>
    <default class="sole">
      <geom contype="1" conaffinity="5" friction="1.0 0.02 0.001" solref="0.015 1" solimp="0.9 0.95 0.001" rgba="0.2 0.2 0.25 1"/>
    </default>
    <default class="limb">
      <geom contype="4" conaffinity="4" solref="0.004 1" solimp="0.95 0.99 0.001"/>
    </default>
    <default class="hittable">
      <geom contype="2" conaffinity="2"/>
    </default>
  </default>

  <asset>
    <texture name="grid" type="2d" builtin="checker" rgb1="0.85 0.85 0.85" rgb2="0.75 0.75 0.75" width="512" height="512"/>
    <material name="grid" texture="grid" texrepeat="8 8"/>
  </asset>

  <worldbody>
    <light pos="0 0 3" dir="0 0 -1" directional="true"/>
    <geom name="floor" type="plane" size="0 0 0.05" material="grid" contype="1" conaffinity="1" friction="1.0 0.02 0.001"/>

    <body name="trunk" pos="0 0 0.62">
      <freejoint name="root"/>
      <site name="imu" pos="0 0 0.03" size="0.01"/>
      <geom name="pelvis" class="hittable" type="box" pos="0 0 0.03" size="0.08 0.11 0.05" mass="6" rgba="0.3 0.45 0.7 1"/>
      <geom name="torso" type="box" pos="0 0 0.25" size="0.08 0.12 0.17" mass="14" rgba="0.3 0.45 0.7 1"/>
      <!-- The ball hits the bumper, not the torso box: a massless (no mass, no inertia), collision-only
           vertical cylinder around the torso whose round section makes every contact normal horizontal
           and through the trunk's vertical axis, so a ball aimed at that axis pushes along its line. Its
           radius encloses the torso box (half-diagonal 0.144 m) and its height is the box's. -->
      <geom name="bumper" class="hittable" type="cylinder" pos="0 0 0.25" size="0.145 0.17" mass="0" rgba="0.3 0.45 0.7 0.12"/>
      <geom name="head" class="hittable" type="sphere" pos="0 0 0.50" size="0.07" mass="2" rgba="0.85 0.85 0.9 1"/>

      <body name="left_hip_yaw_link" pos="0 0.09 0">
        <joint name="left_hip_yaw" axis="0 0 1" range="-30 30" actuatorfrcrange="-40 40"/>
        <inertial pos="0 0 0" mass="0.3" diaginertia="0.0004 0.0004 0.0004"/>
        <body name="left_hip_roll_link">
          <joint name="left_hip_roll" axis="1 0 0" range="-25 35" actuatorfrcrange="-80 80"/>
          <inertial pos="0 0 0" mass="0.3" diaginertia="0.0004 0.0004 0.0004"/>
          <body name="left_thigh">
            <joint name="left_hip_pitch" axis="0 1 0" range="-110 35" actuatorfrcrange="-120 120"/>
            <geom name="left_thigh" class="limb" type="capsule" fromto="0 0 0 0 0 -0.30" size="0.045" mass="2.0"/>
            <body name="left_shank" pos="0 0 -0.30">
              <joint name="left_knee" axis="0 1 0" range="0 140" actuatorfrcrange="-150 150"/>
              <geom name="left_shank" class="limb" type="capsule" fromto="0 0 0 0 0 -0.30" size="0.04" mass="1.2"/>
              <body name="left_ankle_link" pos="0 0 -0.30">
                <joint name="left_ankle_pitch" axis="0 1 0" range="-55 45" actuatorfrcrange="-80 80"/>
                <inertial pos="0 0 0" mass="0.1" diaginertia="0.0001 0.0001 0.0001"/>
                <body name="left_foot">
                  <joint name="left_ankle_roll" axis="1 0 0" range="-30 30" actuatorfrcrange="-40 40"/>
                  <geom name="left_sole" class="sole" type="box" pos="0.02 0 -0.045" size="0.12 0.06 0.015" mass="0.8"/>
                  <site name="left_sole" pos="0.02 0 -0.06" size="0.01"/>
                  <site name="left_ankle" pos="0 0 0" size="0.01"/>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>

      <body name="right_hip_yaw_link" pos="0 -0.09 0">
        <joint name="right_hip_yaw" axis="0 0 1" range="-30 30" actuatorfrcrange="-40 40"/>
        <inertial pos="0 0 0" mass="0.3" diaginertia="0.0004 0.0004 0.0004"/>
        <body name="right_hip_roll_link">
          <joint name="right_hip_roll" axis="1 0 0" range="-35 25" actuatorfrcrange="-80 80"/>
          <inertial pos="0 0 0" mass="0.3" diaginertia="0.0004 0.0004 0.0004"/>
          <body name="right_thigh">
            <joint name="right_hip_pitch" axis="0 1 0" range="-110 35" actuatorfrcrange="-120 120"/>
            <geom name="right_thigh" class="limb" type="capsule" fromto="0 0 0 0 0 -0.30" size="0.045" mass="2.0"/>
            <body name="right_shank" pos="0 0 -0.30">
              <joint name="right_knee" axis="0 1 0" range="0 140" actuatorfrcrange="-150 150"/>
              <geom name="right_shank" class="limb" type="capsule" fromto="0 0 0 0 0 -0.30" size="0.04" mass="1.2"/>
              <body name="right_ankle_link" pos="0 0 -0.30">
                <joint name="right_ankle_pitch" axis="0 1 0" range="-55 45" actuatorfrcrange="-80 80"/>
                <inertial pos="0 0 0" mass="0.1" diaginertia="0.0001 0.0001 0.0001"/>
                <body name="right_foot">
                  <joint name="right_ankle_roll" axis="1 0 0" range="-30 30" actuatorfrcrange="-40 40"/>
                  <geom name="right_sole" class="sole" type="box" pos="0.02 0 -0.045" size="0.12 0.06 0.015" mass="0.8"/>
                  <site name="right_sole" pos="0.02 0 -0.06" size="0.01"/>
                  <site name="right_ankle" pos="0 0 0" size="0.01"/>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>
    </body>

    <!-- The pushing ball: a rigid body that hits only the trunk; parked below the floor between pushes.
         gravcomp keeps its flight straight so the launch speed is the impact speed. -->
    <body name="ball" pos="0 0 -5" gravcomp="1">
      <freejoint name="ball"/>
      <geom name="ball" class="hittable" type="sphere" size="0.06" mass="2.0" solref="0.003 0.6" rgba="0.9 0.3 0.2 1"/>
    </body>
  </worldbody>

  <contact>
    <!-- a shank reaches down to its own ankle, just above its sole: not a collision -->
    <exclude body1="left_shank" body2="left_foot"/>
    <exclude body1="right_shank" body2="right_foot"/>
  </contact>

  <actuator>
    <intvelocity name="left_hip_yaw_servo" joint="left_hip_yaw" actrange="-3.2 3.2"/>
    <intvelocity name="left_hip_roll_servo" joint="left_hip_roll" actrange="-3.2 3.2"/>
    <intvelocity name="left_hip_pitch_servo" joint="left_hip_pitch" actrange="-3.2 3.2"/>
    <intvelocity name="left_knee_servo" joint="left_knee" actrange="-3.2 3.2"/>
    <intvelocity name="left_ankle_pitch_servo" joint="left_ankle_pitch" actrange="-3.2 3.2"/>
    <intvelocity name="left_ankle_roll_servo" joint="left_ankle_roll" actrange="-3.2 3.2"/>
    <intvelocity name="right_hip_yaw_servo" joint="right_hip_yaw" actrange="-3.2 3.2"/>
    <intvelocity name="right_hip_roll_servo" joint="right_hip_roll" actrange="-3.2 3.2"/>
    <intvelocity name="right_hip_pitch_servo" joint="right_hip_pitch" actrange="-3.2 3.2"/>
    <intvelocity name="right_knee_servo" joint="right_knee" actrange="-3.2 3.2"/>
    <intvelocity name="right_ankle_pitch_servo" joint="right_ankle_pitch" actrange="-3.2 3.2"/>
    <intvelocity name="right_ankle_roll_servo" joint="right_ankle_roll" actrange="-3.2 3.2"/>
    <motor name="left_hip_yaw_ff" joint="left_hip_yaw"/>
    <motor name="left_hip_roll_ff" joint="left_hip_roll"/>
    <motor name="left_hip_pitch_ff" joint="left_hip_pitch"/>
    <motor name="left_knee_ff" joint="left_knee"/>
    <motor name="left_ankle_pitch_ff" joint="left_ankle_pitch"/>
    <motor name="left_ankle_roll_ff" joint="left_ankle_roll"/>
    <motor name="right_hip_yaw_ff" joint="right_hip_yaw"/>
    <motor name="right_hip_roll_ff" joint="right_hip_roll"/>
    <motor name="right_hip_pitch_ff" joint="right_hip_pitch"/>
    <motor name="right_knee_ff" joint="right_knee"/>
    <motor name="right_ankle_pitch_ff" joint="right_ankle_pitch"/>
    <motor name="right_ankle_roll_ff" joint="right_ankle_roll"/>
  </actuator>

  <sensor>
    <accelerometer name="pelvis_accel" site="imu"/>
    <gyro name="pelvis_gyro" site="imu"/>
    <!-- 6-axis force/torque sensors at the ankle point, between the ankle link and the foot (foot frame). -->
    <force name="left_ankle_force" site="left_ankle"/>
    <torque name="left_ankle_torque" site="left_ankle"/>
    <force name="right_ankle_force" site="right_ankle"/>
    <torque name="right_ankle_torque" site="right_ankle"/>
  </sensor>
</mujoco>
