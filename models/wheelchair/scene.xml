<!-- Stand-alone scene: the chair on level ground. The env replaces the floor by its terrain. -->
<mujoco model="wheelchair_scene">
  <include file="wheelchair.xml"/>

  <statistic center="0.2 0 0.5" extent="1.6"/>

  <visual>
    <headlight diffuse="0.6 0.6 0.6" ambient="0.3 0.3 0.3" specular="0 0 0"/>
    <global azimuth="-90" elevation="-15" offwidth="640" offheight="480"/>
    <quality shadowsize="0"/>
  </visual>

  <asset>
    <texture name="grid" type="2d" builtin="checker" rgb1="0.55 0.58 0.60" rgb2="0.45 0.48 0.50"
             width="300" height="300" mark="edge" markrgb="0.3 0.3 0.3"/>
    <material name="ground" texture="grid" texrepeat="1 1" texuniform="true" reflectance="0"/>
  </asset>

  <worldbody>
    <light name="sun" pos="0 0 5" dir="0 0 -1" directional="true" castshadow="false"/>
    <geom name="floor" type="plane" size="0 0 0.05" material="ground"/>
  </worldbody>
</mujoco>
