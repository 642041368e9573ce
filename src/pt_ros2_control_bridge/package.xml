<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>pt_ros2_control_bridge</name>
  <version>0.1.0</version>
  <description>ros2_control bridge node: the joints of joint_states as the loop's states, the controls as a forward command controller's command (computed torque with a robot model, limits, a divergence guard).</description>
  <maintainer email="maintainers@pt-control.invalid">pt_control maintainers</maintainer>
  <license>Apache-2.0</license>


  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <exec_depend>pt_core</exec_depend>
  <exec_depend>pt_ros_common</exec_depend>
  <!-- dynamics.model: the computed torque of a robot model (MuJoCo's inverse dynamics) -->
  <exec_depend>pt_mujoco_sim</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
