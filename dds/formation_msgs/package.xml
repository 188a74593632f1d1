<?xml version="1.0"?>
<package format="3">
  <name>formation_msgs</name>
  <version>0.1.0</version>
  <description>Messages of the formation project's DDS runtime (LeaderState, UwbRanges, RobotStatus),
    so that ROS 2 nodes and tools can read them. The runtime itself needs no ROS 2: it uses the
    equivalent IDL in ../idl/formation_msgs.idl.</description>
  <maintainer email="formation@example.org">formation</maintainer>
  <license>MIT</license>
  <buildtool_depend>ament_cmake</buildtool_depend>
  <buildtool_depend>rosidl_default_generators</buildtool_depend>
  <depend>std_msgs</depend>
  <depend>geometry_msgs</depend>
  <exec_depend>rosidl_default_runtime</exec_depend>
  <member_of_group>rosidl_interface_packages</member_of_group>
  <export><build_type>ament_cmake</build_type></export>
</package>
