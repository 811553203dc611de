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
  <include file="workcell.xml"/>

  <!-- Friction grasp: a higher impratio stops the slow creep soft contacts allow under a sustained load. -->
  <option impratio="10"/>

  <worldbody>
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
