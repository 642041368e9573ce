<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>pt_controller</name>
  <version>0.1.0</version>
  <description>Prescribed-time controller node: NTV state/output feedback (Theorems 1-2), sliding mode (Theorem 3) and baselines, with the phase switch at tp.</description>
  <maintainer email="maintainers@pt-control.invalid">pt_control maintainers</maintainer>
  <license>Apache-2.0</license>


  <exec_depend>std_msgs</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>pt_core</exec_depend>
  <exec_depend>pt_ros_common</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
