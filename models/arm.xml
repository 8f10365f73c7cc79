<!--
  Right arm after the ISB recommendation (Wu et al. 2005), as in Fig. 1 of Laidig, Mueller, Seel 2017.

  World: x forward, y left, z up. Upper arm B1 (ISB humerus frame): y from the elbow to the shoulder,
  x anterior, z lateral (to the right), so that at zero joint angles with the arm hanging down
  B1 = Rx(+90 deg) of the world. Elbow: flexion/extension hinge about B1's z (j1 fixed in B1), then a
  fixed carrying-angle rotation about the floating x' axis (forearm body_quat, set at run time), then
  pronation/supination about the forearm's y (its long axis, wrist to elbow; j2 fixed in B2).
  The relative orientation is q_B1B2 = Rz(fe) * Rx(carrying) * Ry(ps): the ISB z-x'-y'' sequence.

  The joints are driven kinematically (qpos, qvel, qacc prescribed); no contacts, no actuators.
  Sensor sites imu1 (upper arm, near the elbow) and imu2 (forearm, near the wrist): their position
  and orientation are overwritten from the scenario's mounting at run time.
-->
<mujoco model="elbowcal_right_arm">
  <compiler angle="degree" autolimits="true"/>
  <option timestep="0.01" gravity="0 0 -9.81" magnetic="0.2 0 -0.45"/>
  <default>
    <geom contype="0" conaffinity="0" density="1000"/>
    <joint limited="false" damping="0"/>
  </default>
  <worldbody>
    <body name="thorax" pos="0 0.18 1.1">
      <geom name="thorax" type="box" size="0.1 0.16 0.28" mass="30"/>
      <body name="upper_arm" pos="0 -0.18 0.22" quat="0.70710678118654752 0.70710678118654752 0 0">
        <joint name="shoulder_flexion" type="hinge" axis="0 0 1"/>
        <joint name="shoulder_abduction" type="hinge" axis="-1 0 0"/>
        <joint name="shoulder_rotation" type="hinge" axis="0 1 0"/>
        <geom name="humerus" type="capsule" fromto="0 0 0 0 -0.30 0" size="0.045" mass="2.0"/>
        <site name="imu1" pos="0 -0.22 0.045" size="0.02 0.015 0.005" type="box"/>
        <body name="elbow" pos="0 -0.30 0">
          <inertial pos="0 0 0" mass="0.01" diaginertia="1e-6 1e-6 1e-6"/>
          <joint name="elbow_flexion" type="hinge" axis="0 0 1"/>
          <body name="forearm" pos="0 0 0" quat="1 0 0 0">
            <joint name="forearm_pronation" type="hinge" axis="0 1 0"/>
            <geom name="radius_ulna" type="capsule" fromto="0 0 0 0 -0.26 0" size="0.035" mass="1.2"/>
            <site name="imu2" pos="0 -0.22 0.035" size="0.02 0.015 0.005" type="box"/>
          </body>
        </body>
      </body>
    </body>
  </worldbody>
  <sensor>
    <gyro name="gyr1" site="imu1"/>
    <accelerometer name="acc1" site="imu1"/>
    <magnetometer name="mag1" site="imu1"/>
    <framequat name="quat1" objtype="site" objname="imu1"/>
    <gyro name="gyr2" site="imu2"/>
    <accelerometer name="acc2" site="imu2"/>
    <magnetometer name="mag2" site="imu2"/>
    <framequat name="quat2" objtype="site" objname="imu2"/>
  </sensor>
</mujoco>
