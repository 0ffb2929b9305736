<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>driver_adapter</name>
  <version>0.1.0</version>
  <description>Adapter between a robot driver speaking the common ROS conventions (sensor_msgs/Range per IR sensor, geometry_msgs/Twist, sensor_msgs/JointState) and the unchanged dpso_robot node.</description>
  <maintainer email="dpso-maintainers@example.com">DPSO maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>dpso_common</exec_depend>
  <exec_depend>dpso_interfaces</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
