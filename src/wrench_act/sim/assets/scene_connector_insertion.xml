<!--
  Industrial-connector scene for the UR5e twin (Hechtl et al., task 4).  World frame = robot base frame.

  socket: the fixed female connector (the task moves it per episode): 4 walls around a 0.032 x 0.017 m opening
    (1 mm total clearance around the 0.031 x 0.016 m male plug, 0.5 mm per side), 0.03 m deep.  A detent plate
    (geom `detent`) spans the opening 0.008 m below the entrance: it stands for the latch springs and blocks the
    plug until the plug presses on it hard enough, then it is switched off (the latch snaps) by the task's state
    machine (wrench_act/sim/tasks/connector_insertion.py).
  plug: the grasped male connector, held by the active weld plug_grasp (operator-held grasp); plug_tip 0.04 m
    beyond the tcp site.
-->
<mujoco model="ur5e_connector_insertion">
  <include file="ur5e_gripper.xml"/>
  <include file="workcell.xml"/>

  <worldbody>
    <body name="socket" pos="0.45 0 0">
      <geom name="socket_wall_px" class="env" type="box" pos="0.026 0 0.015" size="0.01 0.0335 0.015" rgba="0.2 0.2 0.2 1"/>
      <geom name="socket_wall_nx" class="env" type="box" pos="-0.026 0 0.015" size="0.01 0.0335 0.015" rgba="0.2 0.2 0.2 1"/>
      <geom name="socket_wall_py" class="env" type="box" pos="0 0.01925 0.015" size="0.016 0.01075 0.015" rgba="0.2 0.2 0.2 1"/>
      <geom name="socket_wall_ny" class="env" type="box" pos="0 -0.01925 0.015" size="0.016 0.01075 0.015" rgba="0.2 0.2 0.2 1"/>
      <geom name="socket_floor" class="env" type="box" pos="0 0 -0.0025" size="0.036 0.0335 0.0025" rgba="0.2 0.2 0.2 1"/>
      <geom name="detent" class="env" type="box" pos="0 0 0.0215" size="0.016 0.0085 0.0005" rgba="0.9 0.7 0.1 1"/>
      <site name="socket_bottom" pos="0 0 0" size="0.003" rgba="1 1 0 1" group="4"/>
      <site name="socket_top" pos="0 0 0.03" size="0.003" rgba="1 1 0 1" group="4"/>
    </body>

    <body name="plug" pos="0.45 0 0.14" quat="0 -0.7071067811865476 0.7071067811865476 0">
      <freejoint name="plug_free"/>
      <geom name="plug" type="box" size="0.008 0.0155 0.03" mass="0.06" contype="8" conaffinity="1" condim="3" priority="1"
            solref="0.004 1" solimp="0.95 0.99 0.001" friction="0.3 0.005 0.0001" rgba="0.1 0.5 0.2 1"/>
      <site name="plug_tip" pos="0 0 0.03" size="0.003" rgba="1 0 1 1" group="4"/>
    </body>
  </worldbody>

  <equality>
    <!-- Operator-held grasp: plug pose relative to gripper_base (pos, quat). -->
    <weld name="plug_grasp" body1="gripper_base" body2="plug" relpose="0 0 0.175 1 0 0 0"
          solref="0.004 1" solimp="0.99 0.999 0.001"/>
  </equality>

  <keyframe>
    <!--
      home: elbow-up "pointing down" pose, tool z = world -z, tool x = world -y (fingers close along world y),
      tcp at (0.45, 0, 0.15) m, solved numerically (DLS IK on this model).  Fingers closed on the plug
      (pad faces at +-0.010 m = q 0.025), plug placed where the weld holds it (centre at z 0.14, tip at 0.11).
    -->
    <key name="home"
         qpos="2.8408577336 -1.6230860251 2.0779781442 -2.0256884459 -1.5707963268 -0.3007349200
               0.025 0.025
               0.45 0 0.14 0 -0.7071067811865476 0.7071067811865476 0"
         ctrl="2.8408577336 -1.6230860251 2.0779781442 -2.0256884459 -1.5707963268 -0.3007349200 0.025"/>
  </keyframe>
</mujoco>
