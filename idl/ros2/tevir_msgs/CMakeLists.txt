# The ROS 2 package of tevir's messages: copy this folder into a colcon workspace's src/ and
# build it there (colcon build --packages-select tevir_msgs). tevir itself does not need ROS.
cmake_minimum_required(VERSION 3.8)
project(tevir_msgs)

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(std_msgs REQUIRED)

rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/Reward.msg"
  DEPENDENCIES std_msgs)

ament_export_dependencies(rosidl_default_runtime)
ament_package()
