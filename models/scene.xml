<!--
  The MICYCLE unicycle (unicycle.xml) on a flat floor, Menagerie style: the robot file holds no floor or lights.
  View it with:  python -m mujoco.viewer --mjcf models/scene.xml
-->
<mujoco model="unicycle scene">
  <include file="unicycle.xml"/>

  <statistic center="0 0 0.4" extent="1.2"/>

  <visual>
    <headlight diffuse="0.6 0.6 0.6" ambient="0.3 0.3 0.3" specular="0 0 0"/>
    <global azimuth="90" elevation="-15"/>
  </visual>

  <asset>
    <texture type="2d" name="groundplane" builtin="checker" mark="edge" rgb1="0.2 0.3 0.4" rgb2="0.1 0.2 0.3"
             markrgb="0.8 0.8 0.8" width="300" height="300"/>
    <material name="groundplane" texture="groundplane" texuniform="true" texrepeat="5 5" reflectance="0.2"/>
  </asset>

  <worldbody>
    <light pos="0 -1 2" dir="0 0.5 -1" directional="true"/>
    <!-- The floor is z = 0, MuJoCo's default contact settings: the tyre has priority 1, so its own friction,
         solref and solimp are the tyre-floor contact's, whatever the floor's are. -->
    <geom name="floor" type="plane" size="0 0 0.05" material="groundplane"/>
  </worldbody>
</mujoco>
