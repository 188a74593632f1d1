# A ROS 2 (ament) package, built by colcon in a ROS 2 workspace, not by the formation project's CMake:
# copy or symlink this directory into <workspace>/src and run `colcon build --packages-select formation_msgs`.
cmake_minimum_required(VERSION 3.8)
project(formation_msgs)
find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(std_msgs REQUIRED)
find_package(geometry_msgs REQUIRED)
rosidl_generate_interfaces(${PROJECT_NAME}
  msg/LeaderState.msg msg/NeighborState.msg msg/UwbRange.msg msg/UwbRanges.msg msg/RobotStatus.msg
  DEPENDENCIES std_msgs geometry_msgs)
ament_export_dependencies(rosidl_default_runtime)
ament_package()
