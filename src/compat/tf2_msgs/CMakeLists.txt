# tf2_msgs/TFMessage for environments without a ROS install: the PyPI wheel set has no tf2_msgs.
# Same type name and definition as the upstream interface, so /tf is wire-compatible with RViz,
# Foxglove and tf2 on a real Jazzy graph. scripts/setup.sh skips this package when a tf2_msgs is
# already installed (e.g. /opt/ros/jazzy).
cmake_minimum_required(VERSION 3.8)
project(tf2_msgs)
find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(geometry_msgs REQUIRED)
rosidl_generate_interfaces(${PROJECT_NAME} "msg/TFMessage.msg" DEPENDENCIES geometry_msgs)
ament_export_dependencies(rosidl_default_runtime)
ament_package()
