# Client-side tools. The full client library and evaluation worker grow here.
add_library(tevir_clients STATIC synthetic_scene.cc)
target_link_libraries(tevir_clients PUBLIC tevir_model)
tevir_warnings(tevir_clients)

add_executable(tevir-play play_main.cc)
target_link_libraries(tevir-play PRIVATE tevir_clients tevir_dds CLI11::CLI11
  nlohmann_json::nlohmann_json)
tevir_warnings(tevir-play)
