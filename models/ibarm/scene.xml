<mujoco model="ibarm scene">
  <include file="ibarm.xml"/>

  <!-- laboratory testbed at 1 g (§3.3, table 4.41 measured on IBARM at 1 g) -->
  <option gravity="0 0 -9.81"/>

  <statistic center="0.4 0 0.2" extent="1.2"/>

  <visual>
    <headlight diffuse="0.6 0.6 0.6" ambient="0.3 0.3 0.3" specular="0 0 0"/>
    <global azimuth="120" elevation="-20"/>
  </visual>

  <asset>
    <texture name="grid" type="2d" builtin="checker" rgb1="0.55 0.55 0.6" rgb2="0.45 0.45 0.5"
      width="300" height="300" mark="edge" markrgb="0.2 0.2 0.2"/>
    <material name="floor" texture="grid" texrepeat="8 8" reflectance="0"/>
  </asset>

  <worldbody>
    <light name="top" pos="0 0 3" dir="0 0 -1" directional="true"/>
    <geom name="floor" type="plane" size="2 2 0.05" material="floor"/>
  </worldbody>
</mujoco>
