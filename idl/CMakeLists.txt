# The wire contract: idlc generates C types from tevir.idl; the C++ layer wraps them.
idlc_generate(TARGET tevir_idl_gen FILES tevir.idl DEFAULT_EXTENSIBILITY appendable)

# The generated .c is C and is compiled exactly once, here.
add_library(tevir_dds STATIC
  dds.cc
  dds_config.cc
  dds_error.cc
  messages.cc
  qos.cc
  stop_signals.cc)
target_link_libraries(tevir_dds PRIVATE tevir_idl_gen PUBLIC CycloneDDS::ddsc Threads::Threads)
target_include_directories(tevir_dds PRIVATE ${CMAKE_CURRENT_BINARY_DIR}/..)
tevir_warnings(tevir_dds)
add_subdirectory(ros2)
