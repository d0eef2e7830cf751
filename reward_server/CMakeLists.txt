add_subdirectory(core)
add_subdirectory(model)

add_library(tevir_service STATIC
  service/episode_store.cc
  service/observation_decoder.cc
  service/reward_service.cc
  service/score.cc
  service/server_config.cc
  service/server_node.cc)
target_link_libraries(tevir_service
  PUBLIC tevir_core tevir_model tevir_dds nlohmann_json::nlohmann_json spdlog::spdlog
  PRIVATE yaml-cpp)
tevir_warnings(tevir_service)

# The learned encoder and plan source for the server (links libtorch; tevir_service does not).
add_library(tevir_server_models STATIC service/rnd_bank.cc service/server_bench.cc service/server_models.cc
  service/step_bench.cc)
target_link_libraries(tevir_server_models PUBLIC tevir_service tevir_torch_model
  PRIVATE spdlog::spdlog)
tevir_warnings(tevir_server_models)

add_executable(tevir-server main.cc)
target_link_libraries(tevir-server PRIVATE tevir_server_models CLI11::CLI11)
# `tevir-server bench` runs the load generator beside it (clients/load/).
add_dependencies(tevir-server tevir-load)
tevir_warnings(tevir-server)

add_executable(tevir-train train_main.cc)
target_link_libraries(tevir-train PRIVATE tevir_train CLI11::CLI11)
# tevir-train collects datasets by running tevir-sim (docs/dataset.md).
add_dependencies(tevir-train tevir-sim)
tevir_warnings(tevir-train)
