# The sim bridge: MuJoCo 2.2 scenes of the eleven tasks (physics), headless EGL rendering, and
# tevir-sim (DDS peer, dataset collector, evaluator, benchmark).
# Debian's mujoco CMake package lists include folders of MuJoCo's private dependencies
# (qhull, ...) that its -dev package does not install, so use the library and header directly.
find_library(MUJOCO_LIBRARY mujoco REQUIRED)
find_path(MUJOCO_INCLUDE_DIR mujoco/mujoco.h REQUIRED)
add_library(tevir_mujoco_lib INTERFACE)
target_link_libraries(tevir_mujoco_lib INTERFACE ${MUJOCO_LIBRARY})
target_include_directories(tevir_mujoco_lib SYSTEM INTERFACE ${MUJOCO_INCLUDE_DIR})

# Physics: scenes, tasks, experts, success tests. No rendering, no DDS.
file(GLOB tevir_sim_task_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/tasks/*.cc)
add_library(tevir_mujoco STATIC mujoco_error.cc)
target_link_libraries(tevir_mujoco PUBLIC tevir_mujoco_lib)
tevir_warnings(tevir_mujoco)

add_library(tevir_sim_physics STATIC
  sim_env.cc
  ${tevir_sim_task_sources})
target_link_libraries(tevir_sim_physics PUBLIC tevir_mujoco tevir_core)
tevir_warnings(tevir_sim_physics)

# Headless rendering: EGL (device or Mesa surfaceless) and MuJoCo's offscreen renderer.
find_package(OpenGL REQUIRED COMPONENTS EGL OpenGL)
add_library(tevir_sim_render STATIC
  egl_context.cc
  renderer.cc)
target_link_libraries(tevir_sim_render PUBLIC tevir_mujoco tevir_model
  PRIVATE OpenGL::EGL OpenGL::OpenGL)
tevir_warnings(tevir_sim_render)

# The bridge, the collector, evaluation, benchmark and contact sheet, and the tool.
add_library(tevir_sim STATIC
  bench.cc
  bridge_node.cc
  collector.cc
  contact_sheet.cc
  evaluate.cc)
target_link_libraries(tevir_sim PUBLIC tevir_sim_physics tevir_sim_render tevir_dds
  spdlog::spdlog PRIVATE nlohmann_json::nlohmann_json)
tevir_warnings(tevir_sim)

add_executable(tevir-sim main.cc)
target_link_libraries(tevir-sim PRIVATE tevir_sim CLI11::CLI11 nlohmann_json::nlohmann_json)
tevir_warnings(tevir-sim)
