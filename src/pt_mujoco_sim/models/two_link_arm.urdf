<?xml version="1.0"?>
<!-- The two-link arm of two_link_arm.xml as a URDF (what a ROS robot description holds):
     the joints' effort limits become MuJoCo's actuator force ranges, and pt_mujoco_sim adds
     one motor per joint with that range (URDF has no actuators). -->
<robot name="two_link_arm">
  <mujoco>
    <compiler fusestatic="false" discardvisual="true"/>
    <option timestep="0.001" integrator="RK4" gravity="0 0 -9.81"/>
  </mujoco>
  <link name="base"/>
  <link name="link1">
    <inertial>
      <origin xyz="0.25 0 0" rpy="0 0 0"/>
      <mass value="1.0"/>
      <inertia ixx="0.001" ixy="0" ixz="0" iyy="0.0208333333333" iyz="0" izz="0.0208333333333"/>
    </inertial>
  </link>
  <link name="link2">
    <inertial>
      <origin xyz="0.2 0 0" rpy="0 0 0"/>
      <mass value="0.5"/>
      <inertia ixx="0.0005" ixy="0" ixz="0" iyy="0.00666666666667" iyz="0" izz="0.00666666666667"/>
    </inertial>
  </link>
  <joint name="joint1" type="continuous">
    <parent link="base"/>
    <child link="link1"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit effort="20.0" velocity="20.0"/>
    <dynamics damping="0.05"/>
  </joint>
  <joint name="joint2" type="continuous">
    <parent link="link1"/>
    <child link="link2"/>
    <origin xyz="0.5 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit effort="10.0" velocity="20.0"/>
    <dynamics damping="0.05"/>
  </joint>
</robot>
