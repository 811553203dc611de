<!--
  Fan-insertion scene for the UR5e twin (Hechtl et al., task 3).  World frame = robot base frame.

  fan: a free plastic part (0.06 kg), 34 x 30 x 90 mm overall: a housing on a bridge with two 12 mm prongs that
    leave a 20 mm slot underneath; the fingers grip the housing.  Picked with a real friction grasp like the fuse (it bears on the gripper housing).
  casing: the metal casing (fixed body; the task moves it per episode), top at z = 0.04, with a 19 mm rib on top
    (1 mm total clearance in the slot, 0.5 mm a side; 24 mm long and 8 mm high, so the fingers pass beside and above it).  The fan is mounted when its prongs straddle the rib and
    rest on the casing top; a misaligned fan lands its prongs on the rib's edges and jams there (contact and
    friction only, no scripted rule).
-->
<mujoco model="ur5e_fan_insertion">
  <include file="ur5e_gripper.xml"/>
  <include file="workcell.xml"/>

  <!-- Friction grasp: a higher impratio stops the slow creep soft contacts allow under a sustained load. -->
  <option impratio="10"/>

  <worldbody>
    <body name="pick_area" pos="0.40 -0.15 0">
      <geom name="pick_area" type="box" pos="0 0 0.0005" size="0.03 0.03 0.0005" contype="0" conaffinity="0" rgba="0.3 0.6 0.3 1"/>
    </body>

    <body name="casing" pos="0.45 0.12 0">
      <geom name="casing" class="env" type="box" pos="0 0 0.02" size="0.04 0.04 0.02" rgba="0.55 0.57 0.6 1"/>
      <geom name="rib" class="env" type="box" pos="0 0 0.044" size="0.0095 0.012 0.004" rgba="0.6 0.62 0.65 1"/>
      <site name="mount" pos="0 0 0.04" size="0.003" rgba="1 1 0 1" group="4"/>
    </body>

    <body name="fan" pos="0.40 -0.15 0.045">
      <freejoint name="fan_free"/>
      <geom name="fan_prong_px" class="env" type="box" pos="0.0135 0 -0.039" size="0.0035 0.015 0.006" mass="0.005"
            condim="4" friction="0.8 0.02 0.0002" solref="0.004 1" solimp="0.95 0.99 0.001" rgba="0.15 0.15 0.15 1"/>
      <geom name="fan_prong_nx" class="env" type="box" pos="-0.0135 0 -0.039" size="0.0035 0.015 0.006" mass="0.005"
            condim="4" friction="0.8 0.02 0.0002" solref="0.004 1" solimp="0.95 0.99 0.001" rgba="0.15 0.15 0.15 1"/>
      <geom name="fan_bridge" class="env" type="box" pos="0 0 -0.029" size="0.017 0.015 0.004" mass="0.01"
            condim="4" friction="0.8 0.02 0.0002" solref="0.004 1" solimp="0.95 0.99 0.001" rgba="0.15 0.15 0.15 1"/>
      <geom name="fan_housing" class="env" type="box" pos="0 0 0.01" size="0.017 0.015 0.035" mass="0.04"
            condim="4" friction="1.0 0.02 0.0002" solref="0.004 1" solimp="0.95 0.99 0.001" rgba="0.2 0.2 0.25 1"/>
      <site name="fan_top" pos="0 0 0.045" size="0.003" rgba="1 0 1 1" group="4"/>
      <site name="fan_bottom" pos="0 0 -0.045" size="0.003" rgba="1 0 1 1" group="4"/>
    </body>
  </worldbody>

  <keyframe>
    <!--
      home: elbow-up "pointing down" pose, tool z = world -z, tool x = world -y (fingers close along world y),
      tcp at (0.45, 0, 0.15) m, solved numerically (DLS IK on this model).  Fingers open
      (pad faces at +-0.010 m = q 0.025), fan part standing in the pick area.
    -->
    <key name="home"
         qpos="2.8408577336 -1.6230860251 2.0779781442 -2.0256884459 -1.5707963268 -0.3007349200
               0 0
               0.40 -0.15 0.045 1 0 0 0"
         ctrl="2.8408577336 -1.6230860251 2.0779781442 -2.0256884459 -1.5707963268 -0.3007349200 0"/>
  </keyframe>
</mujoco>
