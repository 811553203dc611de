<!--
  Peg-in-hole scene for the UR5e twin.  World frame = robot base frame (DH frame 0), table top at z = 0.

  hole_block: fixed body (no joint); the Python side moves it per episode by writing model.body_pos.
    Nominal (0.45, 0, 0).  0.08 x 0.08 x 0.03 m block of 4 box walls around a 0.02005 m square through-hole
    (0.05 mm total clearance around the 0.020 m square peg: the tightest at which both scripted operators
    stay above 90 % success, benchmarks/peg_clearance.py and docs/learning.md; PegInsertionParams.clearance_m
    resizes it), plus a
    floor plate under the hole whose top face is the hole bottom (z = 0 in the block frame, flush with the
    table).
  peg: 0.020 x 0.020 x 0.060 m box, 0.05 kg, free joint.  The active weld peg_grasp stands for the
    operator-held grasp: the peg frame has the tool's axes, its centre 0.175 m from the flange along tool z,
    so peg_tip (the +z face, the lower face when the tool points down) is 0.04 m beyond the tcp site.
    The peg does not collide with the fingers (contype 8 / conaffinity 1; set the peg geom's conaffinity to 5
    to enable finger contacts); it collides with the table and the hole block.
-->
<mujoco model="ur5e_peg_insertion">
  <include file="ur5e_gripper.xml"/>
  <include file="workcell.xml"/>

  <asset>
    <material name="hole_block" rgba="0.25 0.45 0.7 1"/>
    <material name="peg" rgba="0.85 0.2 0.2 1"/>
  </asset>

  <worldbody>
    <body name="hole_block" pos="0.45 0 0">
      <geom name="hole_wall_px" class="env" type="box" pos="0.0250125 0 0.015" size="0.0149875 0.04 0.015" material="hole_block"/>
      <geom name="hole_wall_nx" class="env" type="box" pos="-0.0250125 0 0.015" size="0.0149875 0.04 0.015" material="hole_block"/>
      <geom name="hole_wall_py" class="env" type="box" pos="0 0.0250125 0.015" size="0.010025 0.0149875 0.015" material="hole_block"/>
      <geom name="hole_wall_ny" class="env" type="box" pos="0 -0.0250125 0.015" size="0.010025 0.0149875 0.015" material="hole_block"/>
      <geom name="hole_floor" class="env" type="box" pos="0 0 -0.0025" size="0.04 0.04 0.0025" material="hole_block"/>
      <site name="hole_bottom" pos="0 0 0" size="0.003" rgba="1 1 0 1" group="4"/>
      <site name="hole_top" pos="0 0 0.03" size="0.003" rgba="1 1 0 1" group="4"/>
    </body>

    <body name="peg" pos="0.45 0 0.14" quat="0 -0.7071067811865476 0.7071067811865476 0">
      <freejoint name="peg_free"/>
      <geom name="peg" type="box" size="0.01 0.01 0.03" mass="0.05" contype="8" conaffinity="1" condim="3" priority="1"
            solref="0.004 1" solimp="0.95 0.99 0.001"
            friction="0.4 0.005 0.0001" material="peg"/>
      <site name="peg_tip" pos="0 0 0.03" size="0.003" rgba="1 0 1 1" group="4"/>
    </body>
  </worldbody>

  <equality>
    <!-- Operator-held grasp: peg pose relative to gripper_base (pos, quat). -->
    <weld name="peg_grasp" body1="gripper_base" body2="peg" relpose="0 0 0.175 1 0 0 0"
          solref="0.004 1" solimp="0.99 0.999 0.001"/>
  </equality>

  <keyframe>
    <!--
      home: elbow-up "pointing down" pose, tool z = world -z, tool x = world -y (fingers close along world y),
      tcp at (0.45, 0, 0.15) m, solved numerically (DLS IK on this model).  Fingers closed on the peg
      (pad faces at +-0.010 m = q 0.025), peg placed where the weld holds it (centre at z 0.14, tip at 0.11).
    -->
    <key name="home"
         qpos="2.8408577336 -1.6230860251 2.0779781442 -2.0256884459 -1.5707963268 -0.3007349200
               0.025 0.025
               0.45 0 0.14 0 -0.7071067811865476 0.7071067811865476 0"
         ctrl="2.8408577336 -1.6230860251 2.0779781442 -2.0256884459 -1.5707963268 -0.3007349200 0.025"/>
  </keyframe>
</mujoco>
