<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>pt_bringup</name>
  <version>0.1.0</version>
  <description>Parameter files, launch files and the demo runner of pt_control.</description>
  <maintainer email="maintainers@pt-control.invalid">pt_control maintainers</maintainer>
  <license>Apache-2.0</license>


  <exec_depend>rclpy</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>lifecycle_msgs</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>launch</exec_depend>
  <exec_depend>launch_ros</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>pt_core</exec_depend>
  <exec_depend>pt_ros_common</exec_depend>
  <exec_depend>pt_bag</exec_depend>
  <!-- started by the launch file and the demo -->
  <exec_depend>pt_plant_sim</exec_depend>
  <exec_depend>pt_observer</exec_depend>
  <exec_depend>pt_controller</exec_depend>
  <exec_depend>pt_ros2_control_bridge</exec_depend>
  <exec_depend>pt_mujoco_sim</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
