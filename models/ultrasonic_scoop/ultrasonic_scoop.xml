<mujoco model="ultrasonic_scoop">
  <!-- Ultrasonic (piezoelectric) sampler with the curved scoop (§3.6, §4.4, table 4.38). The
       scoop mesh comes from dem.geometry.curved_scoop (models/build_assets.py); its frame origin
       is the centre of the bottom curvature, on the wrist joint axis (§3.6). -->
  <compiler angle="radian" meshdir="assets" autolimits="true"/>

  <option timestep="0.001" integrator="implicitfast"/>

  <default>
    <default class="ultrasonic_scoop">
      <default class="visual">
        <geom group="2" contype="0" conaffinity="0" density="0" rgba="0.75 0.75 0.78 1"/>
        <default class="scoop_mesh">
          <!-- Al 6061-T6 (table 4.38): the mesh gives mass and inertia -->
          <geom type="mesh" density="2700" rgba="0.85 0.6 0.3 1"/>
        </default>
      </default>
      <default class="collision">
        <geom group="3" density="0"/>
      </default>
      <!-- scooping span 17 deg and deposit 40 deg (table 4.38) fit in -1 .. 1.5 rad -->
      <default class="scoop_wrist">
        <joint type="hinge" axis="0 1 0" range="-1 1.5" damping="0.01" armature="0.001"/>
        <position kp="200" kv="2" inheritrange="1"/>
      </default>
    </default>
  </default>

  <asset>
    <mesh name="curved_scoop" file="curved_scoop.stl" inertia="exact"/>
  </asset>

  <worldbody>
    <body name="scoop_mount_link" childclass="ultrasonic_scoop">
      <!-- piezoelectric actuator housing and mounting interface (mass assumed) -->
      <inertial pos="0.015 0 0" mass="0.4" diaginertia="0.0002 0.0002 0.0002"/>
      <geom name="scoop_mount_visual" class="visual" type="cylinder" size="0.02 0.015"
        pos="0.015 0 0" zaxis="0 1 0"/>
      <body name="scoop_link" pos="0.03 0 0">
        <joint name="scoop_wrist_joint" class="scoop_wrist"/>
        <!-- double-ended horn from the joint to the scoop (mass assumed) -->
        <inertial pos="0 0 -0.05" mass="0.15" diaginertia="0.00013 0.00013 0.00001"/>
        <geom name="horn_visual" class="visual" type="capsule" size="0.006"
          fromto="0 0 0 0 0 -0.094"/>
        <geom name="scoop_visual" class="scoop_mesh" mesh="curved_scoop"/>
        <!-- centre of the scoop cavity and its open front (leading) edge -->
        <site name="scoop_site" pos="0 0 -0.097" group="4"/>
        <site name="scoop_tip_site" pos="0.01 0 -0.0995" group="4"/>
      </body>
    </body>
  </worldbody>

  <actuator>
    <position name="scoop_wrist" joint="scoop_wrist_joint" class="scoop_wrist"/>
  </actuator>

  <keyframe>
    <key name="home" qpos="0" ctrl="0"/>
  </keyframe>

  <sensor>
    <jointpos name="scoop_wrist_pos" joint="scoop_wrist_joint"/>
    <framepos name="scoop_site_pos" objtype="site" objname="scoop_site"/>
  </sensor>
</mujoco>
