<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>hil_adapter_bridge</name>
  <version>0.1.0</version>
  <description>Chip emulators (ICM-20689, IST8310, MS5611, u-blox M8N), bit-level buses, FPGA UDP link, software FPGA and MAVLink HIL bridge.</description>
  <maintainer email="dev@hil-fault-lab.invalid">hil-fault-lab developers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>hil_msgs</exec_depend>
  <exec_depend>hil_common</exec_depend>
  <exec_depend>hil_dynamics</exec_depend>
  <exec_depend>hil_faults</exec_depend>
  <exec_depend>hil_sensors</exec_depend>
  <exec_depend>hil_drivers</exec_depend>

  <exec_depend>python3-numpy</exec_depend>
  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
