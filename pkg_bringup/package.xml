<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>pkg_bringup</name>
  <version>0.1.0</version>
  <description>Bring-up: runs of the graph, the paper's study, scenario configs</description>
  <maintainer email="lab@localhost">Adaptive control lab</maintainer>
  <license>Apache-2.0</license>
  <exec_depend>pkg_analysis</exec_depend>
  <exec_depend>pkg_common</exec_depend>
  <exec_depend>pkg_controllers</exec_depend>
  <exec_depend>pkg_disturbance</exec_depend>
  <exec_depend>pkg_mcap</exec_depend>
  <exec_depend>pkg_plant</exec_depend>
  <exec_depend>pkg_viz</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <test_depend>python3-pytest</test_depend>
  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
