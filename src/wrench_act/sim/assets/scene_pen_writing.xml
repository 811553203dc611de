<!--
  Pen-writing scene for the UR5e twin (Hechtl et al., task 5).  World frame = robot base frame, table top at z = 0.

  box: a cardboard box (fixed body; the task moves it per episode and, for pen_writing_raised, 2.5 cm up) whose top
    carries a sheet of paper (geom `paper`, 0.2 x 0.15 m, 0.5 mm thick).  Top of the paper at z = 0.0505 m nominally.
  pen: 0.010 m diameter cylinder, 0.06 m long, 0.02 kg, free joint, held by the active weld pen_grasp (the
    operator-held grasp, as for the peg); pen_tip is 0.04 m beyond the tcp site.
  Writing, tearing and puncturing are decided by the task from the measured pen-paper contact force
  (wrench_act/sim/tasks/pen_writing.py).
-->
<mujoco model="ur5e_pen_writing">
  <include file="ur5e_gripper.xml"/>
  <include file="workcell.xml"/>

  <worldbody>
    <body name="box" pos="0.45 0 0">
      <geom name="cardboard" class="env" type="box" pos="0 0 0.025" size="0.12 0.09 0.025" rgba="0.72 0.55 0.35 1"/>
      <geom name="paper" class="env" type="box" pos="0 0 0.05025" size="0.1 0.075 0.00025" rgba="0.97 0.97 0.95 1"/>
      <site name="paper_top" pos="0 0 0.0505" size="0.003" rgba="0 0 1 1" group="4"/>
    </body>

    <body name="pen" pos="0.45 0 0.14" quat="0 -0.7071067811865476 0.7071067811865476 0">
      <freejoint name="pen_free"/>
      <geom name="pen" type="cylinder" size="0.005 0.03" mass="0.02" contype="8" conaffinity="1" condim="3" priority="1"
            solref="0.004 1" solimp="0.95 0.99 0.001" friction="0.2 0.005 0.0001" rgba="0.1 0.1 0.6 1"/>
      <site name="pen_tip" pos="0 0 0.03" size="0.003" rgba="1 0 1 1" group="4"/>
    </body>
  </worldbody>

  <equality>
    <!-- Operator-held grasp: pen pose relative to gripper_base (pos, quat). -->
    <weld name="pen_grasp" body1="gripper_base" body2="pen" relpose="0 0 0.175 1 0 0 0"
          solref="0.004 1" solimp="0.99 0.999 0.001"/>
  </equality>

  <keyframe>
    <!--
      home: elbow-up "pointing down" pose, tool z = world -z, tool x = world -y (fingers close along world y),
      tcp at (0.45, 0, 0.15) m, solved numerically (DLS IK on this model).  Fingers closed on the pen
      (pad faces at +-0.010 m = q 0.025), pen placed where the weld holds it (centre at z 0.14, tip at 0.11).
    -->
    <key name="home"
         qpos="2.8408577336 -1.6230860251 2.0779781442 -2.0256884459 -1.5707963268 -0.3007349200
               0.025 0.025
               0.45 0 0.14 0 -0.7071067811865476 0.7071067811865476 0"
         ctrl="2.8408577336 -1.6230860251 2.0779781442 -2.0256884459 -1.5707963268 -0.3007349200 0.025"/>
  </keyframe>
</mujoco>
