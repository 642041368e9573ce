<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>pt_bag</name>
  <version>0.1.0</version>
  <description>rosbag2 bags of pt_control: recorder, replay, plots and CSV export.</description>
  <maintainer email="maintainers@pt-control.invalid">pt_control maintainers</maintainer>
  <license>Apache-2.0</license>


  <exec_depend>rclpy</exec_depend>
  <!-- the message types of the loop's topics, imported by type name (record_node, replay) -->
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <!-- rosbags comes from pip (this key installs it with pip); README gives the version range -->
  <exec_depend>python3-rosbags-pip</exec_depend>
  <exec_depend>python3-ruamel.yaml</exec_depend>
  <exec_depend>pt_core</exec_depend>
  <exec_depend>pt_ros_common</exec_depend>

  <test_depend>python3-pytest</test_depend>
  <test_depend>python3-yaml</test_depend>
  <test_depend>mcap-ros2-support</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
