<!--
  UR5e arm + parallel gripper + ATI Axia80 F/T sensor + wrist camera, primitive geoms only (no meshes).

  Kinematics and link masses / centres of mass: Universal Robots, "DH parameters for calculations of
  kinematics and dynamics", UR5e row (standard DH, T_i = Rz(theta_i) Tz(d_i) Tx(a_i) Rx(alpha_i)):
      d     = [0.1625, 0,      0,       0.1333, 0.0997, 0.0996] m
      a     = [0,      -0.425, -0.3922, 0,      0,      0     ] m
      alpha = [pi/2,   0,      0,       pi/2,   -pi/2,  0     ] rad
      mass  = [3.761,  8.058,  2.846,   1.37,   1.3,    0.365 ] kg
      CoM (in DH link frame i) = [0,-0.02561,0.00193], [0.2125,0,0.11336], [0.15,0,0.0265],
                                 [0,-0.0018,0.01634], [0,0.0018,0.01634], [0,0,-0.001159] m

  Construction: the frame of body i IS the DH frame i for every q.  Body i sits in body i-1 at
  pos = (a_i, 0, d_i), quat = Rx(alpha_i) (its pose at theta_i = 0), and its hinge turns it about DH axis
  z_{i-1}, written in frame i: anchor = -Rx(alpha_i)^T (a_i, 0, d_i), axis = Rx(alpha_i)^T z.  Rotating
  about that axis through that point equals Rz(theta_i) applied before the fixed part, so
  pose(attachment_site) = T01 T02 ... T56 exactly (site at the origin of wrist_3_link = DH frame 6).
  Hence the inertial pos values below are the published CoMs verbatim.

  Inertias are NOT published in that table: diagonal inertias come from a solid-cylinder approximation
  (I_axis = m r^2 / 2, I_perp = m (3 r^2 + L^2) / 12) with the link mass, in the DH link frame:
      link 1: r 0.060, L 0.150, axis y1 | link 2: r 0.054, L 0.425,  axis x2 | link 3: r 0.040, L 0.3922, axis x3
      link 4: r 0.045, L 0.120, axis z4 | link 5: r 0.045, L 0.120,  axis z5 | link 6: r 0.0375, L 0.040, axis z6
  Joint armature (0.1 size-3 joints / 0.05 wrists) stands for the reflected rotor inertia; damping 1.0 / 0.5.
  Actuator force ranges: UR5e max joint torques, 150 Nm (base, shoulder, elbow), 28 Nm (wrists).
  Servo gains kp=2000 kv=100 are placeholders; the Python side overwrites gainprm/biasprm from its config.

  Collision bits: 1 = environment (table, hole block), 2 = arm links, 4 = gripper, 8 = peg.
  Arm: contype 2 / conaffinity 1 (hits the environment only, never itself or the gripper).
  Gripper: contype 4 / conaffinity 1 (hits the environment only).  The environment (scene file) uses
  contype 1 / conaffinity 15.
-->
<mujoco model="ur5e_gripper">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.002" integrator="implicitfast" cone="elliptic"/>

  <default>
    <default class="ur5e">
      <joint axis="0 0 1" range="-6.283185307179586 6.283185307179586"/>
      <general gaintype="fixed" biastype="affine" gainprm="2000" biasprm="0 -2000 -100"
               ctrlrange="-6.283185307179586 6.283185307179586"/>
      <geom contype="2" conaffinity="1" material="ur_grey" condim="3"/>
      <default class="size3">
        <joint armature="0.1" damping="1.0"/>
        <general forcerange="-150 150"/>
        <default class="size3_elbow">
          <joint range="-3.141592653589793 3.141592653589793"/>
          <general ctrlrange="-3.141592653589793 3.141592653589793"/>
        </default>
      </default>
      <default class="size1">
        <joint armature="0.05" damping="0.5"/>
        <general forcerange="-28 28"/>
      </default>
      <default class="ur_cap">
        <geom material="ur_blue"/>
      </default>
    </default>
    <default class="gripper">
      <geom contype="4" conaffinity="1" condim="3" material="gripper_black"/>
      <joint type="slide" range="0 0.03" armature="0.001" damping="2.0"/>
      <default class="finger_pad">
        <geom condim="4" friction="1.5 0.02 0.0002" material="pad_rubber"/>
      </default>
    </default>
  </default>

  <asset>
    <material name="ur_grey" rgba="0.75 0.76 0.78 1"/>
    <material name="ur_blue" rgba="0.49 0.678 0.8 1"/>
    <material name="ur_black" rgba="0.12 0.12 0.12 1"/>
    <material name="ft_silver" rgba="0.6 0.6 0.62 1"/>
    <material name="gripper_black" rgba="0.18 0.18 0.2 1"/>
    <material name="pad_rubber" rgba="0.85 0.45 0.1 1"/>
  </asset>

  <worldbody>
    <!-- DH frame 0: base at the world origin, z up, on the table top (z = 0). Fixed (no joint). -->
    <body name="base_link" childclass="ur5e">
      <inertial pos="0 0 0.03" mass="4.0" diaginertia="0.0072 0.0072 0.0113"/>
      <geom name="base_geom" type="cylinder" pos="0 0 0.043" size="0.075 0.043" material="ur_black"/>

      <!-- DH frame 1 -->
      <body name="shoulder_link" pos="0 0 0.1625" quat="0.7071067811865476 0.7071067811865476 0 0">
        <inertial pos="0 -0.02561 0.00193" mass="3.761" diaginertia="0.0104368 0.0067698 0.0104368"/>
        <joint name="shoulder_pan_joint" class="size3" pos="0 -0.1625 0" axis="0 1 0"/>
        <geom name="shoulder_pan_housing" class="ur_cap" type="cylinder" size="0.06" fromto="0 -0.075 0 0 0 0"/>
        <geom name="shoulder_lift_housing" class="ur_cap" type="cylinder" size="0.06" fromto="0 0 -0.06 0 0 0.07"/>

        <!-- DH frame 2 (origin on the elbow axis) -->
        <body name="upper_arm_link" pos="-0.425 0 0">
          <inertial pos="0.2125 0 0.11336" mass="8.058" diaginertia="0.0117486 0.127164 0.127164"/>
          <joint name="shoulder_lift_joint" class="size3" pos="0.425 0 0" axis="0 0 1"/>
          <geom name="upper_arm_shoulder_hub" class="ur_cap" type="cylinder" size="0.06" fromto="0.425 0 0.07 0.425 0 0.19"/>
          <geom name="upper_arm_tube" type="capsule" size="0.047" fromto="0.37 0 0.138 0.055 0 0.138"/>
          <geom name="upper_arm_elbow_hub" class="ur_cap" type="cylinder" size="0.052" fromto="0 0 0.075 0 0 0.19"/>

          <!-- DH frame 3 (origin on the wrist 1 axis) -->
          <body name="forearm_link" pos="-0.3922 0 0">
            <inertial pos="0.15 0 0.0265" mass="2.846" diaginertia="0.0022768 0.0376196 0.0376196"/>
            <joint name="elbow_joint" class="size3_elbow" pos="0.3922 0 0" axis="0 0 1"/>
            <geom name="forearm_elbow_hub" class="ur_cap" type="cylinder" size="0.05" fromto="0.3922 0 -0.05 0.3922 0 0.07"/>
            <geom name="forearm_tube" type="capsule" size="0.038" fromto="0.34 0 0.01 0.045 0 0.01"/>
            <geom name="forearm_wrist_hub" type="cylinder" size="0.04" fromto="0 0 -0.03 0 0 0.085"/>

            <!-- DH frame 4 -->
            <body name="wrist_1_link" pos="0 0 0.1333" quat="0.7071067811865476 0.7071067811865476 0 0">
              <inertial pos="0 -0.0018 0.01634" mass="1.37" diaginertia="0.00233756 0.00233756 0.00138713"/>
              <joint name="wrist_1_joint" class="size1" pos="0 -0.1333 0" axis="0 1 0"/>
              <geom name="wrist_1_housing" class="ur_cap" type="cylinder" size="0.04" fromto="0 -0.045 0 0 0.045 0"/>
              <geom name="wrist_1_neck" type="cylinder" size="0.038" fromto="0 0 0 0 0 0.055"/>

              <!-- DH frame 5 -->
              <body name="wrist_2_link" pos="0 0 0.0997" quat="0.7071067811865476 -0.7071067811865476 0 0">
                <inertial pos="0 0.0018 0.01634" mass="1.3" diaginertia="0.00221813 0.00221813 0.00131625"/>
                <joint name="wrist_2_joint" class="size1" pos="0 0.0997 0" axis="0 -1 0"/>
                <geom name="wrist_2_housing" class="ur_cap" type="cylinder" size="0.04" fromto="0 -0.045 0 0 0.045 0"/>
                <geom name="wrist_2_neck" type="cylinder" size="0.038" fromto="0 0 0 0 0 0.068"/>

                <!-- DH frame 6 = tool flange -->
                <body name="wrist_3_link" pos="0 0 0.0996">
                  <inertial pos="0 0 -0.001159" mass="0.365" diaginertia="0.000176987 0.000176987 0.000256641"/>
                  <joint name="wrist_3_joint" class="size1" pos="0 0 -0.0996" axis="0 0 1"/>
                  <geom name="flange" type="cylinder" size="0.0375" fromto="0 0 -0.03 0 0 0" material="ur_black"/>
                  <site name="attachment_site" pos="0 0 0" size="0.005" rgba="1 0 0 1" group="4"/>

                  <!--
                    Gripper assembly, bolted to the flange (frame = DH frame 6, z out of the flange).
                    Masses: Axia80 F/T sensor 0.30 kg (cylinder ~82 mm dia x 25 mm), gripper housing 0.45 kg,
                    camera + mount 0.05 kg, fingers 2 x 0.10 kg: 1.00 kg in total.  Inertia from the geoms.
                    The F/T sensor measures what the flange exerts on this subtree (the whole gripper plus,
                    through the peg_grasp weld, a held peg), in the ft_sensor site frame.
                  -->
                  <body name="gripper_base" childclass="gripper">
                    <site name="ft_sensor" pos="0 0 0" size="0.006" rgba="0 1 0 1" group="4"/>
                    <geom name="ft_sensor_body" type="cylinder" pos="0 0 0.0127" size="0.041 0.0127" mass="0.3" material="ft_silver"/>
                    <geom name="gripper_housing" type="box" pos="0 0 0.0575" size="0.05 0.03 0.0325" mass="0.45"/>
                    <geom name="wrist_camera_mount" type="box" pos="0 -0.0475 0.0725" size="0.02 0.0175 0.0175" mass="0.05"/>
                    <!-- TCP: between the finger pads (pads span 0.14..0.17 m, fingertips at 0.17 m), 0.165 m from the flange,
                         same axes as attachment_site. -->
                    <site name="tcp" pos="0 0 0.165" size="0.005" rgba="0 0 1 1" group="4"/>
                    <!-- Wrist camera on a mount at the housing's -y side, 0.06 m off the tool axis, looking along
                         tool +z tilted 20 deg towards the axis (the view centre crosses it 0.09 m beyond the tcp). -->
                    <camera name="wrist" pos="0 -0.06 0.092" xyaxes="1 0 0 0 -0.9396926207859084 0.3420201433256687" fovy="58"/>

                    <!-- Fingers slide along tool x; q = 0 open (pad faces at x = +-0.035), q > 0 closes (q = 0.025: faces at
                         +-0.010, on the 0.020 peg; q = 0.03: +-0.005).  The peg reaches 0.035 m beyond the fingertips,
                         more than the 0.03 m hole depth, so it can bottom out. -->
                    <body name="left_finger" pos="0.035 0 0.09">
                      <joint name="left_finger_joint" axis="-1 0 0"/>
                      <geom name="left_finger_plate" type="box" pos="0.009 0 0.04" size="0.005 0.012 0.04" mass="0.08"/>
                      <geom name="left_finger_pad" class="finger_pad" type="box" pos="0.002 0 0.065" size="0.002 0.011 0.015" mass="0.02"/>
                    </body>
                    <body name="right_finger" pos="-0.035 0 0.09">
                      <joint name="right_finger_joint" axis="1 0 0"/>
                      <geom name="right_finger_plate" type="box" pos="-0.009 0 0.04" size="0.005 0.012 0.04" mass="0.08"/>
                      <geom name="right_finger_pad" class="finger_pad" type="box" pos="-0.002 0 0.065" size="0.002 0.011 0.015" mass="0.02"/>
                    </body>
                  </body>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>

  <equality>
    <!-- Right finger mirrors the left one: q_right = q_left. -->
    <joint name="finger_coupling" joint1="right_finger_joint" joint2="left_finger_joint" polycoef="0 1 0 0 0"
           solref="0.004 1" solimp="0.95 0.99 0.001"/>
  </equality>

  <actuator>
    <general name="shoulder_pan" class="size3" joint="shoulder_pan_joint"/>
    <general name="shoulder_lift" class="size3" joint="shoulder_lift_joint"/>
    <general name="elbow" class="size3_elbow" joint="elbow_joint"/>
    <general name="wrist_1" class="size1" joint="wrist_1_joint"/>
    <general name="wrist_2" class="size1" joint="wrist_2_joint"/>
    <general name="wrist_3" class="size1" joint="wrist_3_joint"/>
    <!-- Gripper: position servo on the left finger (ctrl = closing stroke per finger, m). -->
    <position name="gripper" joint="left_finger_joint" kp="1000" kv="20" ctrlrange="0 0.03" forcerange="-100 100"/>
  </actuator>

  <sensor>
    <force name="ft_force" site="ft_sensor"/>
    <torque name="ft_torque" site="ft_sensor"/>
  </sensor>
</mujoco>
