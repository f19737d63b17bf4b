<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>hil_faults</name>
  <version>0.1.0</version>
  <description>The fault data model and every fault effect (measurement, communication, receiver), the catalogue, the fault-list schema and the fault_injector node of hil-fault-lab.</description>
  <maintainer email="dev@hil-fault-lab.invalid">hil-fault-lab developers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>hil_msgs</exec_depend>
  <exec_depend>hil_common</exec_depend>

  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
