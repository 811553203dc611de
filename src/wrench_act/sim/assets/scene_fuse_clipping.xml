<!--
  Fuse-clipping scene for the UR5e twin (Hechtl et al., task 2).  World frame = robot base frame.

  fuse: a free 18 x 30 x 90 mm block (0.05 kg) standing in a small pick area; picked with a real friction grasp
    (it collides with the finger pads and bears on the gripper housing, 0.075 m above the tcp site).
  rail: a top-hat rail along x (top at z = 0.02); the task moves it per episode.  A clip detent plate (geom
    `clip_detent`, 6 mm high) sits on the rail at the seat: it carries the fuse until the fuse presses on it hard
    enough, then the task's state machine switches it off (the clip snaps) and the fuse seats on the rail
    (wrench_act/sim/tasks/fuse_clipping.py).
-->
<mujoco model="ur5e_fuse_clipping">
  <include file="ur5e_gripper.xml"/>

  <!-- Friction grasp: a higher impratio stops the slow creep soft contacts allow under a sustained load. -->
  <option impratio="10"/>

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
    <!-- From the -y side, slightly above the work, looking at (0.45, 0, 0.07): the work in view. -->
    <camera name="side" pos="0.45 -0.42 0.16" xyaxes="1 0 0 0 0.20952908873087348 0.9778024140774095" fovy="50"/>

    <body name="pick_area" pos="0.40 -0.15 0">
      <geom name="pick_area" type="box" pos="0 0 0.0005" size="0.03 0.03 0.0005" contype="0" conaffinity="0" rgba="0.3 0.6 0.3 1"/>
    </body>

    <body name="rail" pos="0.45 0.12 0">
      <geom name="rail" class="env" type="box" pos="0 0 0.01" size="0.15 0.0175 0.01" rgba="0.75 0.75 0.78 1"/>
      <geom name="clip_detent" class="env" type="box" pos="0 0 0.023" size="0.012 0.0175 0.003" rgba="0.9 0.7 0.1 1"/>
      <site name="seat" pos="0 0 0.02" size="0.003" rgba="1 1 0 1" group="4"/>
    </body>

    <body name="fuse" pos="0.40 -0.15 0.045">
      <freejoint name="fuse_free"/>
      <geom name="fuse" class="env" type="box" size="0.009 0.015 0.045" mass="0.05" condim="4" friction="1.0 0.02 0.0002"
            solref="0.004 1" solimp="0.95 0.99 0.001" rgba="0.2 0.3 0.8 1"/>
      <site name="fuse_top" pos="0 0 0.045" size="0.003" rgba="1 0 1 1" group="4"/>
      <site name="fuse_bottom" pos="0 0 -0.045" size="0.003" rgba="1 0 1 1" group="4"/>
    </body>
  </worldbody>


  <keyframe>
    <!--
      home: elbow-up "pointing down" pose, tool z = world -z, tool x = world -y (fingers close along world y),
      tcp at (0.45, 0, 0.15) m, solved numerically (DLS IK on this model).  Fingers open
      (pad faces at +-0.010 m = q 0.025), fuse standing in the pick area.
    -->
    <key name="home"
         qpos="2.8408577336 -1.6230860251 2.0779781442 -2.0256884459 -1.5707963268 -0.3007349200
               0 0
               0.40 -0.15 0.045 1 0 0 0"
         ctrl="2.8408577336 -1.6230860251 2.0779781442 -2.0256884459 -1.5707963268 -0.3007349200 0"/>
  </keyframe>
</mujoco>
