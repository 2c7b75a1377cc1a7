<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>nao_live_view</name>
  <version>0.1.0</version>
  <description>Live view: every topic of the graph relayed over the Foxglove WebSocket protocol (ros2msg schemas, CDR messages), with the map -> odom -> base_link -> laser frames.</description>
  <maintainer email="nao-foql@example.org">nao-foql developers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>nav_msgs</exec_depend>
  <!-- foxglove-sdk (PyPI) has no rosdep key: it is pinned in the repository's requirements.txt. -->

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
