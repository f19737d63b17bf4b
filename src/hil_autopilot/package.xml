<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>hil_autopilot</name>
  <version>0.1.0</version>
  <description>Reference autopilot for hil-fault-lab, the default device under test: error-state EKF per IMU with an instance selector, cascaded multirotor control with a control-allocation mixer, mission executor and failsafes. It sees the platform only through sensor samples and actuator commands.</description>
  <maintainer email="dev@hil-fault-lab.invalid">hil-fault-lab developers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>nav_msgs</exec_depend>
  <exec_depend>hil_msgs</exec_depend>
  <exec_depend>hil_common</exec_depend>
  <exec_depend>hil_drivers</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <test_depend>python3-pytest</test_depend>
  <test_depend>hil_dynamics</test_depend>
  <test_depend>hil_sensors</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
