<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>hil_common</name>
  <version>0.1.0</version>
  <description>What every hil-fault-lab node and loader shares: loopback discovery default, the one node main()/spin, the QoS table, stamp helpers, the typed YAML reader, the frame conversions and the base error type.</description>
  <maintainer email="dev@hil-fault-lab.invalid">hil-fault-lab developers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>rclpy</exec_depend>

  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
