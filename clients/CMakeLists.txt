# Client-side tools. The full client library and evaluation worker grow here.
add_library(tevir_clients STATIC observation.cc synthetic_scene.cc)
target_link_libraries(tevir_clients PUBLIC tevir_model tevir_dds)
tevir_warnings(tevir_clients)

add_executable(tevir-play play_main.cc)
target_link_libraries(tevir-play PRIVATE tevir_clients tevir_dds CLI11::CLI11
  nlohmann_json::nlohmann_json)
tevir_warnings(tevir-play)

# Record and replay: tevir-bag (docs/bags.md).
find_package(SQLite3 REQUIRED)
file(READ ${CMAKE_SOURCE_DIR}/idl/tevir.idl TEVIR_IDL_TEXT)
configure_file(bag/protocol_idl.cc.in ${CMAKE_CURRENT_BINARY_DIR}/protocol_idl.cc @ONLY)
add_library(tevir_bag STATIC
  bag/bag_file.cc
  bag/exporter.cc
  bag/player.cc
  bag/recorder.cc
  ${CMAKE_CURRENT_BINARY_DIR}/protocol_idl.cc)
target_link_libraries(tevir_bag PUBLIC tevir_dds tevir_model SQLite::SQLite3
  PRIVATE nlohmann_json::nlohmann_json)
tevir_warnings(tevir_bag)

add_executable(tevir-bag bag/bag_main.cc)
target_link_libraries(tevir-bag PRIVATE tevir_bag tevir_clients CLI11::CLI11
  nlohmann_json::nlohmann_json)
tevir_warnings(tevir-bag)
