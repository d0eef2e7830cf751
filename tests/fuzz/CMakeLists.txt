# The fuzz targets (docs/fuzzing.md), one per parser that takes bytes from outside.
#  - With -DTEVIR_FUZZ=ON and clang (scripts/fuzz) they are libFuzzer executables.
#  - Otherwise (the default and sanitizer builds) they link replay_main.cc, which runs the
#    committed corpus and then random mutations of it, with no coverage guidance.
# Either way each runs for a few seconds as a ctest test, label fuzz.
set(fuzz_corpus ${CMAKE_CURRENT_SOURCE_DIR}/corpus)

function(tevir_fuzz name)
  cmake_parse_arguments(F "" "" "SOURCES;LIBS" ${ARGN})
  if(TEVIR_FUZZ)
    add_executable(${name} ${F_SOURCES})
    target_link_options(${name} PRIVATE -fsanitize=fuzzer)
    set(args -max_total_time=5 -rss_limit_mb=2048 -timeout=10)
  else()
    add_executable(${name} ${F_SOURCES} replay_main.cc)
    tevir_warnings(${name})
    set(args -seconds=3 -rss_limit_mb=2048)
  endif()
  target_link_libraries(${name} PRIVATE ${F_LIBS})
  set_target_properties(${name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/fuzz)
  add_test(NAME Fuzz.${name} COMMAND ${name} ${args} ${fuzz_corpus}/${name})
  set_tests_properties(Fuzz.${name} PROPERTIES LABELS fuzz TIMEOUT 120)
endfunction()

tevir_fuzz(fuzz_image_view SOURCES fuzz_image_view.cc LIBS tevir_service tevir_cell)
tevir_fuzz(fuzz_configs
  SOURCES fuzz_configs.cc
  LIBS tevir_service tevir_cell tevir_bag tevir_rl_config yaml-cpp)
tevir_fuzz(fuzz_bag_files SOURCES fuzz_bag_files.cc LIBS tevir_bag)
tevir_fuzz(fuzz_cdr SOURCES fuzz_cdr.cc LIBS tevir_dds tevir_ros2)
tevir_fuzz(fuzz_score_json SOURCES fuzz_score_json.cc LIBS tevir_service)
