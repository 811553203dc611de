<!--
  The work cell every task scene shares: the table (top at z = 0 in the robot base frame), the light, the `top`
  and `side` cameras, the `env` collision class and the renderer settings (no shadows, no MSAA: each costs tens of
  ms per camera on the CPU renderer).  A task scene includes ur5e_gripper.xml, then this file, then adds its parts.
-->
<mujoco model="workcell">
  <statistic center="0.35 0 0.2" extent="1.0"/>

  <visual>
    <headlight diffuse="0.5 0.5 0.5" ambient="0.35 0.35 0.35" specular="0 0 0"/>
    <quality shadowsize="0" offsamples="0"/>
    <global offwidth="640" offheight="480" azimuth="150" elevation="-25"/>
  </visual>

  <default>
    <default class="env">
      <geom contype="1" conaffinity="15" condim="3" friction="0.6 0.005 0.0001"/>
    </default>
  </default>

  <asset>
    <texture name="table_tex" type="2d" builtin="checker" rgb1="0.55 0.45 0.35" rgb2="0.5 0.4 0.3" width="256" height="256"/>
    <material name="table" texture="table_tex" texrepeat="8 8" reflectance="0"/>
  </asset>

  <worldbody>
    <light name="sun" pos="0.3 0 1.5" dir="0 0 -1" directional="true" castshadow="false" diffuse="0.6 0.6 0.6"/>

    <geom name="table" class="env" type="box" pos="0.3 0 -0.025" size="0.8 0.8 0.025" material="table"/>

    <!-- Above the workspace, looking down (tilted 21 deg back towards the robot so the gripper does not hide the work). -->
    <camera name="top" pos="0.8 0 0.9" xyaxes="0 1 0 -0.9320390859672263 0 0.3624596445427491" fovy="50"/>
    <!-- From the -y side, slightly above the work, looking at (0.45, 0, 0.07). -->
    <camera name="side" pos="0.45 -0.42 0.16" xyaxes="1 0 0 0 0.20952908873087348 0.9778024140774095" fovy="50"/>
  </worldbody>
</mujoco>
