<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>hil_drivers</name>
  <version>0.1.0</version>
  <description>PX4-style sensor drivers (ICM-20689, IST8310, MS5611, u-blox UBX) over a small bus transaction protocol: the one driver implementation the MAVLink replay and the reference autopilot's board support share.</description>
  <maintainer email="dev@hil-fault-lab.invalid">hil-fault-lab developers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>python3-numpy</exec_depend>
  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
