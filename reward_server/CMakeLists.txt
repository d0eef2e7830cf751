add_subdirectory(core)
add_subdirectory(model)

add_library(tevir_service STATIC
  service/observation_decoder.cc
  service/reward_service.cc
  service/score.cc
  service/server_config.cc
  service/server_node.cc)
target_link_libraries(tevir_service
  PUBLIC tevir_core tevir_model tevir_dds nlohmann_json::nlohmann_json spdlog::spdlog
  PRIVATE yaml-cpp)
tevir_warnings(tevir_service)

add_executable(tevir-server main.cc)
target_link_libraries(tevir-server PRIVATE tevir_service CLI11::CLI11)
tevir_warnings(tevir-server)
