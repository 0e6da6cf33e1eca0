<mujoco model="ibarm">
  <!-- IBARM manipulation testbed (§3.3): 3-DOF arm, base and wrist force-torque sensors, weight
       off-loading force with its load cell, tool mount after the wrist sensor. Link lengths
       and masses are assumptions (the dissertation gives none); see README.md. -->
  <compiler angle="radian" meshdir="assets" autolimits="true"/>

  <!-- implicitfast: stiff position servos (kp = 5e4 diverges with Euler). -->
  <option timestep="0.001" integrator="implicitfast" cone="elliptic" impratio="10"
    noslip_iterations="10" solver="Newton"/>

  <default>
    <default class="ibarm">
      <joint type="hinge" damping="1" armature="0.01"/>
      <default class="visual">
        <geom group="2" contype="0" conaffinity="0" density="0" rgba="0.8 0.8 0.82 1"/>
      </default>
      <default class="collision">
        <geom group="3" density="0"/>
      </default>
      <!-- role classes: the joint range and its servo's control range come from one place -->
      <default class="shoulder_yaw">
        <joint axis="0 0 1" range="-3.1416 3.1416"/>
        <position kp="50000" kv="500" inheritrange="1"/>
      </default>
      <default class="shoulder_pitch">
        <joint axis="0 1 0" range="-1.5708 1.5708"/>
        <position kp="50000" kv="500" inheritrange="1"/>
      </default>
      <default class="elbow">
        <joint axis="0 1 0" range="-2.618 2.618"/>
        <position kp="20000" kv="200" inheritrange="1"/>
      </default>
      <default class="offload">
        <!-- constant vertical off-loading force (N), world +Z -->
        <joint type="slide" axis="0 0 1" damping="0" armature="0"/>
        <motor ctrlrange="0 100"/>
      </default>
      <default class="offload_follower">
        <joint type="slide" damping="0" armature="0"/>
      </default>
      <default class="ft_sensor">
        <site type="cylinder" size="0.04 0.01" group="4" rgba="0.9 0.5 0.1 1"/>
      </default>
    </default>
  </default>

  <worldbody>
    <!-- stand height: the scoop bottom touches z = 0 in the home pose -->
    <body name="base_link" pos="0 0 0.14" childclass="ibarm">
      <inertial pos="0 0 0.05" mass="3" diaginertia="0.01 0.01 0.01"/>
      <geom name="base_visual" class="visual" type="cylinder" size="0.06 0.05" pos="0 0 0.05"/>
      <!-- base-mounted force-torque sensor between the stand and the arm (§3.3) -->
      <site name="base_ft_site" class="ft_sensor"/>
      <body name="shoulder_link" pos="0 0 0.1">
        <joint name="shoulder_yaw_joint" class="shoulder_yaw"/>
        <inertial pos="0 0 0.05" mass="2" diaginertia="0.006 0.006 0.004"/>
        <geom name="shoulder_visual" class="visual" type="cylinder" size="0.05 0.05" pos="0 0 0.05"/>
        <body name="upper_arm_link" pos="0 0 0.1">
          <joint name="shoulder_pitch_joint" class="shoulder_pitch"/>
          <inertial pos="0.25 0 0" mass="2" diaginertia="0.001 0.042 0.042"/>
          <geom name="upper_arm_visual" class="visual" type="capsule" size="0.03"
            fromto="0 0 0 0.5 0 0"/>
          <body name="forearm_link" pos="0.5 0 0">
            <joint name="elbow_joint" class="elbow"/>
            <inertial pos="0.2 0 0" mass="1.5" diaginertia="0.0008 0.02 0.02"/>
            <geom name="forearm_visual" class="visual" type="capsule" size="0.025"
              fromto="0 0 0 0.4 0 0"/>
            <site name="elbow_site" group="4"/>
            <body name="wrist_ft_link" pos="0.4 0 0">
              <inertial pos="0.015 0 0" mass="0.3" diaginertia="0.0002 0.0002 0.0002"/>
              <geom name="wrist_ft_visual" class="visual" type="cylinder" size="0.035 0.015"
                pos="0.015 0 0" zaxis="1 0 0" rgba="0.9 0.5 0.1 1"/>
              <!-- wrist-mounted force-torque sensor, then the tool mounting interface (§3.3) -->
              <site name="wrist_ft_site" class="ft_sensor" zaxis="1 0 0"/>
              <site name="attachment_site" pos="0.03 0 0" group="4"/>
            </body>
          </body>
        </body>
      </body>
    </body>
    <!-- Weight off-loading mechanism (§3.3): a gravity-compensated 1 kg cable end that
         follows the elbow horizontally on two free slides and pulls it up with the force of
         the vertical slide's motor; offload_connect ties it to the elbow, so the base sensor
         sees the off-loaded weight. Its load cell is offload_force. -->
    <body name="offload_link" pos="0.5 0 0.34" gravcomp="1" childclass="ibarm">
      <joint name="offload_x_joint" class="offload_follower" axis="1 0 0"/>
      <joint name="offload_y_joint" class="offload_follower" axis="0 1 0"/>
      <joint name="offload_joint" class="offload"/>
      <inertial pos="0 0 0" mass="1" diaginertia="0.001 0.001 0.001"/>
      <site name="offload_cable_site" group="4"/>
    </body>
  </worldbody>

  <equality>
    <!-- stiff cable: time constant 2 timesteps -->
    <connect name="offload_connect" body1="offload_link" body2="forearm_link" anchor="0 0 0"
      solref="0.002 1"/>
  </equality>

  <actuator>
    <position name="shoulder_yaw" joint="shoulder_yaw_joint" class="shoulder_yaw"/>
    <position name="shoulder_pitch" joint="shoulder_pitch_joint" class="shoulder_pitch"/>
    <position name="elbow" joint="elbow_joint" class="elbow"/>
    <motor name="offload" joint="offload_joint" class="offload"/>
  </actuator>

  <keyframe>
    <!-- forearm horizontal, 30 N off-loading -->
    <key name="home" qpos="0 0.5 -0.5 -0.061209 0 -0.239713" ctrl="0 0.5 -0.5 30"/>
  </keyframe>

  <sensor>
    <force name="base_ft_force" site="base_ft_site"/>
    <torque name="base_ft_torque" site="base_ft_site"/>
    <force name="wrist_ft_force" site="wrist_ft_site"/>
    <torque name="wrist_ft_torque" site="wrist_ft_site"/>
    <actuatorfrc name="offload_force" actuator="offload"/>
    <jointpos name="shoulder_yaw_pos" joint="shoulder_yaw_joint"/>
    <jointpos name="shoulder_pitch_pos" joint="shoulder_pitch_joint"/>
    <jointpos name="elbow_pos" joint="elbow_joint"/>
  </sensor>
</mujoco>
