<!-- The scene: floor, light and a side camera tracking the walker, around models/walker.xml. -->
<mujoco model="walker_scene">
  <include file="walker.xml"/>

  <visual>
    <!-- offscreen buffer large enough for 1280x720 frames -->
    <global offwidth="1280" offheight="720" azimuth="-90" elevation="-10"/>
    <headlight ambient="0.4 0.4 0.4" diffuse="0.6 0.6 0.6"/>
  </visual>

  <asset>
    <texture name="grid" type="2d" builtin="checker" width="512" height="512"
             rgb1="0.85 0.85 0.85" rgb2="0.7 0.7 0.7"/>
    <material name="grid" texture="grid" texrepeat="2 2" texuniform="true"/>
  </asset>

  <worldbody>
    <!-- level floor at z = 0; contype 0 / conaffinity 1: only the feet (contype 1) touch it -->
    <geom name="floor" type="plane" size="0 0 0.05" material="grid" contype="0" conaffinity="1"
          condim="3"/>
    <light name="sun" pos="0 -2 4" dir="0 0.5 -1" directional="true"/>
    <!-- side view from -y, following the walker's centre of mass -->
    <camera name="side" mode="trackcom" pos="0 -3.2 0.8" xyaxes="1 0 0 0 0.2 1"/>
  </worldbody>
</mujoco>
