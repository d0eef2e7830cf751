# The client library (RewardClient, SimClient) and the client-side tools.
add_library(tevir_clients STATIC child_peer.cc observation.cc plot.cc reward_client.cc sim_client.cc
  synthetic_scene.cc)
target_link_libraries(tevir_clients PUBLIC tevir_model tevir_dds PRIVATE spdlog::spdlog
  opencv_imgcodecs opencv_imgproc)
tevir_warnings(tevir_clients)

# Two short programs that show the library (docs/clients.md).
foreach(example score_frames sim_episode)
  add_executable(${example} examples/${example}.cc)
  target_link_libraries(${example} PRIVATE tevir_clients CLI11::CLI11)
  tevir_warnings(${example})
endforeach()

# tevir-load, the load generator (docs/BENCHMARKS.md); `tevir-server bench` runs it.
add_library(tevir_load STATIC load/load_generator.cc)
target_link_libraries(tevir_load PUBLIC tevir_clients tevir_dds nlohmann_json::nlohmann_json
  PRIVATE opencv_imgcodecs opencv_imgproc)
tevir_warnings(tevir_load)
add_executable(tevir-load load/load_main.cc)
target_link_libraries(tevir-load PRIVATE tevir_load CLI11::CLI11)
tevir_warnings(tevir-load)

add_executable(tevir-play play_main.cc)
target_link_libraries(tevir-play PRIVATE tevir_clients tevir_dds CLI11::CLI11
  nlohmann_json::nlohmann_json)
tevir_warnings(tevir-play)

# Record and replay: tevir-bag (docs/bags.md).
find_package(SQLite3 REQUIRED)
# MCAP chunk compression (docs/rosbag2.md).
find_package(PkgConfig REQUIRED)
pkg_check_modules(LZ4 REQUIRED IMPORTED_TARGET liblz4)
pkg_check_modules(ZSTD REQUIRED IMPORTED_TARGET libzstd)
file(READ ${CMAKE_SOURCE_DIR}/idl/tevir.idl TEVIR_IDL_TEXT)
configure_file(bag/protocol_idl.cc.in ${CMAKE_CURRENT_BINARY_DIR}/protocol_idl.cc @ONLY)
file(READ ${CMAKE_SOURCE_DIR}/idl/ros2/tevir_msgs/msg/Reward.msg TEVIR_REWARD_MSG_TEXT)
configure_file(bag/reward_msg.cc.in ${CMAKE_CURRENT_BINARY_DIR}/reward_msg.cc @ONLY)
add_library(tevir_bag STATIC
  bag/bag_file.cc
  bag/cell_relabeler.cc
  bag/closed_loop.cc
  bag/exporter.cc
  bag/player.cc
  bag/recorder.cc
  bag/relabel_report.cc
  bag/relabel_server.cc
  bag/relabeler.cc
  bag/rosbag2/crc32.cc
  bag/rosbag2/mcap.cc
  bag/rosbag2/rosbag2_bag.cc
  bag/rosbag2/rosbag2_info.cc
  bag/rosbag2/rosbag2_metadata.cc
  bag/rosbag2/sqlite3_storage.cc
  ${CMAKE_CURRENT_BINARY_DIR}/protocol_idl.cc
  ${CMAKE_CURRENT_BINARY_DIR}/reward_msg.cc)
target_link_libraries(tevir_bag PUBLIC tevir_cell tevir_clients tevir_dds tevir_model SQLite::SQLite3
  PRIVATE nlohmann_json::nlohmann_json yaml-cpp PkgConfig::LZ4 PkgConfig::ZSTD)
tevir_warnings(tevir_bag)

add_executable(tevir-bag bag/bag_main.cc)
target_link_libraries(tevir-bag PRIVATE tevir_bag tevir_clients CLI11::CLI11
  nlohmann_json::nlohmann_json)
tevir_warnings(tevir-bag)

# tevir-eval, the reward-quality benchmark (docs/reward-quality.md). The library is torch-free;
# the tool links the server's models for its robustness mode.
add_library(tevir_eval STATIC
  eval/episode.cc
  eval/inside_episode.cc
  eval/metrics.cc
  eval/report.cc
  eval/robustness.cc)
target_link_libraries(tevir_eval PUBLIC tevir_clients tevir_service nlohmann_json::nlohmann_json)
tevir_warnings(tevir_eval)

add_executable(tevir-eval eval/eval_main.cc)
target_link_libraries(tevir-eval PRIVATE tevir_eval tevir_server_models tevir_service
  tevir_sim_physics CLI11::CLI11 spdlog::spdlog)
target_compile_definitions(tevir-eval PRIVATE
  TEVIR_DEFAULT_CONFIG="${CMAKE_SOURCE_DIR}/reward_server/config/default.yaml")
tevir_warnings(tevir-eval)

# tevir-rl, the RL worker (docs/rl.md): SAC in libtorch (sac_agent.cc is its only torch
# source), the DDS environment, the training loop, the study.
# Its config and reward modes are torch-free, so that the fuzz and sanitizer builds check them.
add_library(tevir_rl_config STATIC rl/reward_mode.cc rl/rl_config.cc)
target_link_libraries(tevir_rl_config PUBLIC tevir_dds PRIVATE yaml-cpp)
tevir_warnings(tevir_rl_config)

find_package(Torch REQUIRED)
add_library(tevir_rl STATIC
  rl/dds_environment.cc
  rl/policy.cc
  rl/replay_buffer.cc
  rl/run_report.cc
  rl/sac_agent.cc
  rl/state_oracle.cc
  rl/study.cc
  rl/trace.cc
  rl/trainer.cc)
target_link_libraries(tevir_rl PUBLIC tevir_rl_config tevir_clients tevir_eval tevir_sim_physics
  PRIVATE ${TORCH_LIBRARIES} yaml-cpp nlohmann_json::nlohmann_json opencv_imgcodecs
  opencv_imgproc spdlog::spdlog)
tevir_warnings(tevir_rl)

add_executable(tevir-rl rl/rl_main.cc)
target_link_libraries(tevir-rl PRIVATE tevir_rl CLI11::CLI11 nlohmann_json::nlohmann_json
  spdlog::spdlog)
target_compile_definitions(tevir-rl PRIVATE
  TEVIR_DEFAULT_RL_CONFIG="${CMAKE_SOURCE_DIR}/clients/rl/config/default.yaml"
  TEVIR_DEFAULT_SERVER_CONFIG="${CMAKE_SOURCE_DIR}/reward_server/config/default.yaml")
tevir_warnings(tevir-rl)

# tevir-cell, the robot-cell adapter (docs/robot-cell.md): ROS 2 camera topics in, rewards out.
add_library(tevir_cell STATIC
  cell/camera_player.cc
  cell/cell.cc
  cell/cell_bench.cc
  cell/cell_config.cc
  cell/frame_assembler.cc
  cell/frame_convert.cc)
target_link_libraries(tevir_cell PUBLIC tevir_clients tevir_ros2 tevir_dds
  nlohmann_json::nlohmann_json PRIVATE yaml-cpp spdlog::spdlog opencv_imgcodecs opencv_imgproc)
target_compile_definitions(tevir_cell PRIVATE
  TEVIR_DEFAULT_SERVER_CONFIG="${CMAKE_SOURCE_DIR}/reward_server/config/default.yaml")
tevir_warnings(tevir_cell)

add_executable(tevir-cell cell/cell_main.cc)
target_link_libraries(tevir-cell PRIVATE tevir_cell CLI11::CLI11 spdlog::spdlog)
tevir_warnings(tevir-cell)

# The Python module `tevir` (docs/python.md), when pybind11 is installed.
add_subdirectory(python)
