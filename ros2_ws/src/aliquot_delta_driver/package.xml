<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>aliquot_delta_driver</name>
  <version>0.1.0</version>
  <description>GSK C4-1100 delta robot driver over Modbus RTU/TCP, zone-guarded, with its device emulator.</description>
  <maintainer email="dev@aliquot-cell.example">Aliquot cell team</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>aliquot_msgs_py</exec_depend>
  <exec_depend>aliquot_planner</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-serial</exec_depend>
  <exec_depend>python3-pymodbus</exec_depend>

  <test_depend>python3-pytest</test_depend>
  <test_depend>python3-hypothesis</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
