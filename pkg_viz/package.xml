<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>pkg_viz</name>
  <version>0.1.0</version>
  <description>The live view: the graph in Foxglove (WebSocket), with a 3D scene</description>
  <maintainer email="lab@localhost">Adaptive control lab</maintainer>
  <license>Apache-2.0</license>
  <exec_depend>pkg_common</exec_depend>
  <exec_depend>pkg_controllers</exec_depend>
  <exec_depend>pkg_mcap</exec_depend>
  <exec_depend>pkg_plant</exec_depend>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <test_depend>python3-pytest</test_depend>
  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
