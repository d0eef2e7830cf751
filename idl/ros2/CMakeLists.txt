# ROS 2 on the wire without ROS (docs/robot-cell.md): idlc generates the C types of the ROS 2
# messages (final, so XCDR1 as rmw_cyclonedds); tevir_ros2 is their C++ face.
idlc_generate(TARGET tevir_ros2_gen FILES ros2_interfaces.idl DEFAULT_EXTENSIBILITY final)

add_library(tevir_ros2 STATIC ros2_topic.cc)
target_link_libraries(tevir_ros2 PRIVATE tevir_ros2_gen PUBLIC tevir_dds)
target_include_directories(tevir_ros2 PRIVATE ${CMAKE_CURRENT_BINARY_DIR}/../..)
tevir_warnings(tevir_ros2)
