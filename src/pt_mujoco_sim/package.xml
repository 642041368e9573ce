<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>pt_mujoco_sim</name>
  <version>0.1.0</version>
  <description>A MuJoCo robot as a ros2_control robot (joint_states, a forward command controller's commands), lockstep or real time; the computed torque of a robot model.</description>
  <maintainer email="maintainers@pt-control.invalid">pt_control maintainers</maintainer>
  <license>Apache-2.0</license>


  <exec_depend>rclpy</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <!-- MuJoCo's headless engine from PyPI (mujoco-core, requirements-python.txt's version) -->
  <exec_depend>python3-mujoco-core-pip</exec_depend>
  <exec_depend>pt_core</exec_depend>
  <exec_depend>pt_ros_common</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
