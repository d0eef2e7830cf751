include(GoogleTest)

add_subdirectory(fuzz)

# tevir_test(<name> SOURCES ... LIBS ... [LABELS ...] [REALTIME]): one test binary; each
# GoogleTest case becomes a ctest test carrying the labels (dds, egl, slow). REALTIME marks
# tests with wall-clock windows (cameras at their rates, a recording replayed against a
# server's Task wait): in the sanitizer build, whose server is several times slower, they run
# alone (RUN_SERIAL), since two at once on two cores miss the windows (docs/fuzzing.md).
function(tevir_test name)
  cmake_parse_arguments(T "REALTIME" "" "SOURCES;LIBS;LABELS" ${ARGN})
  add_executable(${name} ${T_SOURCES})
  target_link_libraries(${name} PRIVATE ${T_LIBS} GTest::gtest GTest::gtest_main)
  set_target_properties(${name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/tests)
  tevir_warnings(${name})
  set(labels unit)
  if(T_LABELS)
    set(labels ${T_LABELS})
  endif()
  set(environment "")
  if(TEVIR_SANITIZE AND "egl" IN_LIST labels)
    # Mesa's dlopen'ed llvmpipe driver keeps allocations at exit that LeakSanitizer reports
    # (no symbols once it is unloaded); leak checks are off for the rendering tests only, the
    # address and undefined-behaviour checks stay on.
    set(environment "LSAN_OPTIONS=detect_leaks=0")
  endif()
  # Tests are listed from the sources at configure time, so that their properties (a list of
  # labels among them) can be set directly.
  gtest_add_tests(TARGET ${name} SOURCES ${T_SOURCES} TEST_LIST tests)
  set_tests_properties(${tests} PROPERTIES LABELS "${labels}" TIMEOUT 120)
  if(environment)
    set_tests_properties(${tests} PROPERTIES ENVIRONMENT "${environment}")
  endif()
  if(TEVIR_SANITIZE AND T_REALTIME)
    set_tests_properties(${tests} PROPERTIES RUN_SERIAL TRUE)
  endif()
endfunction()

tevir_test(core_test
  SOURCES
    reward_server/core/episode_metrics_test.cc
    reward_server/core/episode_reward_test.cc
    reward_server/core/key_frames_test.cc
    reward_server/core/multi_view_test.cc
    reward_server/core/projection_test.cc
    reward_server/core/similarity_test.cc
  LIBS tevir_core)

tevir_test(model_test
  SOURCES
    reward_server/model/demo_plan_source_test.cc
    reward_server/model/demonstration_test.cc
    reward_server/model/image_encoder_test.cc
    reward_server/model/paraphrases_test.cc
    reward_server/model/rgb_image_test.cc
    reward_server/model/word_tokenizer_test.cc
  LIBS tevir_model tevir_clients)
target_compile_definitions(model_test PRIVATE TEVIR_SOURCE_DIR="${CMAKE_SOURCE_DIR}")

tevir_test(clients_test
  SOURCES clients/synthetic_scene_test.cc
  LIBS tevir_clients)

tevir_test(service_test
  SOURCES
    reward_server/service/batching_test.cc
    reward_server/service/observation_decoder_test.cc
    reward_server/service/reward_service_test.cc
    reward_server/service/score_test.cc
    reward_server/service/server_config_test.cc
  LIBS tevir_service tevir_clients)

tevir_test(dds_test
  SOURCES idl/dds_test.cc
  LIBS tevir_dds
  LABELS dds)

tevir_test(server_integration_test
  SOURCES reward_server/service/server_integration_test.cc
  LIBS tevir_service tevir_clients
  LABELS dds)
target_compile_definitions(server_integration_test PRIVATE
  TEVIR_SERVER_BIN="$<TARGET_FILE:tevir-server>")
add_dependencies(server_integration_test tevir-server)

tevir_test(hostile_input_test
  SOURCES reward_server/service/hostile_input_test.cc
  LIBS tevir_service tevir_clients
  LABELS dds)
target_compile_definitions(hostile_input_test PRIVATE
  TEVIR_SERVER_BIN="$<TARGET_FILE:tevir-server>")
add_dependencies(hostile_input_test tevir-server)

tevir_test(server_main_test
  SOURCES reward_server/main_test.cc
  LIBS nlohmann_json::nlohmann_json)
target_compile_definitions(server_main_test PRIVATE
  TEVIR_SERVER_BIN="$<TARGET_FILE:tevir-server>"
  TEVIR_TEST_DATA="${CMAKE_CURRENT_SOURCE_DIR}/data"
  TEVIR_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
add_dependencies(server_main_test tevir-server)

tevir_test(sim_env_test
  SOURCES sim_bridge/sim_env_test.cc sim_bridge/shaped_reward_test.cc
  LIBS tevir_sim_physics)

tevir_test(renderer_test
  SOURCES sim_bridge/renderer_test.cc
  LIBS tevir_sim_render tevir_sim_physics
  LABELS egl)

tevir_test(sim_tools_test
  SOURCES
    sim_bridge/collector_test.cc
    sim_bridge/contact_sheet_test.cc
    sim_bridge/evaluate_test.cc
  LIBS tevir_sim
  LABELS egl)

tevir_test(bridge_node_test
  SOURCES sim_bridge/bridge_node_test.cc
  LIBS tevir_sim
  LABELS dds egl)

tevir_test(ros2_topic_test
  SOURCES idl/ros2/ros2_topic_test.cc
  LIBS tevir_ros2
  LABELS dds)

tevir_test(raw_topic_test
  SOURCES idl/raw_topic_test.cc
  LIBS tevir_dds
  LABELS dds)

tevir_test(bag_file_test
  SOURCES clients/bag/bag_file_test.cc
  LIBS tevir_bag)

# rosbag2 folders: metadata.yaml, sqlite3 storage, MCAP, the reader and writer, info.
tevir_test(rosbag2_test
  SOURCES clients/bag/rosbag2_test.cc
  LIBS tevir_bag yaml-cpp nlohmann_json::nlohmann_json)
target_compile_definitions(rosbag2_test PRIVATE TEVIR_BAG_BIN="$<TARGET_FILE:tevir-bag>"
  TEVIR_TEST_DATA="${CMAKE_CURRENT_SOURCE_DIR}/data")
add_dependencies(rosbag2_test tevir-bag)

tevir_test(bag_dds_test
  SOURCES
    clients/bag/crash_test.cc
    clients/bag/recorder_player_test.cc
    clients/bag/relabel_test.cc
  LIBS tevir_bag tevir_clients nlohmann_json::nlohmann_json
  LABELS dds
  REALTIME)
target_compile_definitions(bag_dds_test PRIVATE TEVIR_BAG_BIN="$<TARGET_FILE:tevir-bag>"
  TEVIR_SERVER_BIN="$<TARGET_FILE:tevir-server>")
add_dependencies(bag_dds_test tevir-bag tevir-server)

tevir_test(stop_signals_test
  SOURCES idl/stop_signals_test.cc
  LIBS tevir_dds)

# The sanitizer build covers what does not link libtorch (STYLE.md).
if(NOT TEVIR_SANITIZE)
  tevir_test(torch_model_test
    SOURCES
      reward_server/model/bundle_test.cc
      reward_server/model/fast_encoder_test.cc
      reward_server/model/rnd_test.cc
      reward_server/model/text_encoder_test.cc
      reward_server/model/video_diffusion_test.cc
      reward_server/model/vq_autoencoder_test.cc
    LIBS tevir_torch_model tevir_clients)
  tevir_test(server_models_test
    SOURCES reward_server/service/server_models_test.cc
    LIBS tevir_server_models tevir_clients)
endif()

# The training pipeline collects its tiny dataset with the sim (EGL) and trains with libtorch.
if(NOT TEVIR_SANITIZE)
  tevir_test(train_test
    SOURCES reward_server/model/train/pipeline_test.cc
    LIBS tevir_train tevir_service
    LABELS egl)
  target_compile_definitions(train_test PRIVATE TEVIR_SOURCE_DIR="${CMAKE_SOURCE_DIR}"
    TEVIR_SIM_BIN="$<TARGET_FILE:tevir-sim>")
  add_dependencies(train_test tevir-sim)
endif()

tevir_test(server_restart_test
  SOURCES reward_server/service/server_restart_test.cc
  LIBS tevir_model tevir_dds tevir_clients
  LABELS dds)
target_compile_definitions(server_restart_test PRIVATE
  TEVIR_SERVER_BIN="$<TARGET_FILE:tevir-server>")
add_dependencies(server_restart_test tevir-server)

tevir_test(server_shard_test
  SOURCES reward_server/service/server_shard_test.cc
  LIBS tevir_model tevir_dds tevir_clients
  LABELS dds)
target_compile_definitions(server_shard_test PRIVATE
  TEVIR_SERVER_BIN="$<TARGET_FILE:tevir-server>")
add_dependencies(server_shard_test tevir-server)

# Sim bridge + server with the default bundle + client (needs EGL for the bridge's rendering).
tevir_test(end_to_end_test
  SOURCES reward_server/service/end_to_end_test.cc
  LIBS tevir_sim tevir_dds
  LABELS dds egl)
target_compile_definitions(end_to_end_test PRIVATE
  TEVIR_SERVER_BIN="$<TARGET_FILE:tevir-server>" TEVIR_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
add_dependencies(end_to_end_test tevir-server)

# The client library against a running server and a sim bridge.
tevir_test(reward_client_test
  SOURCES clients/reward_client_test.cc
  LIBS tevir_clients
  LABELS dds)
target_compile_definitions(reward_client_test PRIVATE
  TEVIR_SERVER_BIN="$<TARGET_FILE:tevir-server>")
add_dependencies(reward_client_test tevir-server)

# tevir-load and `tevir-server status` against a tevir-server process.
tevir_test(load_test
  SOURCES clients/load_test.cc
  LIBS tevir_load
  LABELS dds)
target_compile_definitions(load_test PRIVATE
  TEVIR_SERVER_BIN="$<TARGET_FILE:tevir-server>"
  TEVIR_LOAD_BIN="$<TARGET_FILE:tevir-load>"
  TEVIR_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
add_dependencies(load_test tevir-server tevir-load)

tevir_test(sim_client_test
  SOURCES clients/sim_client_test.cc
  LIBS tevir_clients tevir_sim
  LABELS dds egl)

# tevir-eval: metrics, perturbations, the report, and the tool on the tiny bundle.
tevir_test(eval_test
  SOURCES
    clients/eval/metrics_test.cc
    clients/eval/report_test.cc
    clients/eval/robustness_test.cc
  LIBS tevir_eval)

# It trains the tiny bundle with libtorch, so like train_test it stays out of the sanitizer build.
if(NOT TEVIR_SANITIZE)
  tevir_test(eval_main_test
    SOURCES clients/eval/eval_main_test.cc
    LIBS nlohmann_json::nlohmann_json
    LABELS dds egl)
  target_compile_definitions(eval_main_test PRIVATE
    TEVIR_EVAL_BIN="$<TARGET_FILE:tevir-eval>" TEVIR_TRAIN_BIN="$<TARGET_FILE:tevir-train>"
    TEVIR_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
  add_dependencies(eval_main_test tevir-eval tevir-train tevir-server tevir-sim)
endif()

# The README's main-job command, as CI runs it: to completion, with its HTML report, within
# two minutes (the ctest timeout). The build is already done, so the demo skips its setup.
add_test(NAME DemoScript.RunsToCompletionWithItsReport
  COMMAND bash -c "scripts/demo --out \"$0\" && test -s \"$0/report.html\" && test -s \"$0/plan-drawer-open.png\" && grep -q '\"expert\"' \"$0/metrics.json\""
    ${CMAKE_BINARY_DIR}/demo-test-report
  WORKING_DIRECTORY ${CMAKE_SOURCE_DIR})
set_tests_properties(DemoScript.RunsToCompletionWithItsReport PROPERTIES
  LABELS "dds;egl" TIMEOUT 120
  ENVIRONMENT "TEVIR_DEMO_NO_SETUP=1;TEVIR_BUILD_DIR=${CMAKE_BINARY_DIR}")

# tevir-rl: SAC, replay, reward modes and the training loop in-process (a point mass), and the
# tool against a real server and sim bridge (with the server killed mid-run).
if(NOT TEVIR_SANITIZE)
  tevir_test(rl_test
    SOURCES
      clients/rl/replay_buffer_test.cc
      clients/rl/reward_mode_test.cc
      clients/rl/sac_agent_test.cc
      clients/rl/state_oracle_test.cc
      clients/rl/trace_test.cc
      clients/rl/trainer_test.cc
    LIBS tevir_rl)
  target_include_directories(rl_test PRIVATE ${CMAKE_SOURCE_DIR})
  tevir_test(rl_main_test
    SOURCES clients/rl/rl_main_test.cc
    LIBS tevir_eval nlohmann_json::nlohmann_json
    LABELS dds egl)
  target_compile_definitions(rl_main_test PRIVATE
    TEVIR_SERVER_BIN="$<TARGET_FILE:tevir-server>" TEVIR_SIM_BIN="$<TARGET_FILE:tevir-sim>"
    TEVIR_RL_BIN="$<TARGET_FILE:tevir-rl>" TEVIR_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
  add_dependencies(rl_main_test tevir-server tevir-sim tevir-rl)
  set_tests_properties(TevirRlTest.SurvivesAServerKillAndKeepsTraining PROPERTIES TIMEOUT 300)
endif()

tevir_test(cell_unit_test
  SOURCES clients/cell/cell_unit_test.cc
  LIBS tevir_cell opencv_imgcodecs)
target_compile_definitions(cell_unit_test PRIVATE TEVIR_SOURCE_DIR="${CMAKE_SOURCE_DIR}")

tevir_test(cell_test
  SOURCES clients/cell/cell_test.cc
  LIBS tevir_cell tevir_bag tevir_sim_physics tevir_sim_render nlohmann_json::nlohmann_json
  LABELS dds egl
  REALTIME)
target_compile_definitions(cell_test PRIVATE TEVIR_SERVER_BIN="$<TARGET_FILE:tevir-server>"
  TEVIR_BAG_BIN="$<TARGET_FILE:tevir-bag>" TEVIR_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
add_dependencies(cell_test tevir-server tevir-bag)

# scripts/soak (docs/soak.md): its worker and auditor, and its 60-second form across three
# network namespaces (needs root, iproute2 and nftables; skipped, not failed, without them).
add_executable(soak_peer soak/soak_peer.cc)
target_link_libraries(soak_peer PRIVATE tevir_clients CLI11::CLI11)
set_target_properties(soak_peer PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/tests)
tevir_warnings(soak_peer)
add_test(NAME Soak.SixtySecondsAcrossThreeHostsWithKillsAndDrops
  COMMAND scripts/soak --seconds 60 --workers 16 --secure --out ${CMAKE_BINARY_DIR}/soak-test
  WORKING_DIRECTORY ${CMAKE_SOURCE_DIR})
set_tests_properties(Soak.SixtySecondsAcrossThreeHostsWithKillsAndDrops PROPERTIES
  LABELS "soak;dds;egl" TIMEOUT 420 RUN_SERIAL TRUE SKIP_RETURN_CODE 77
  ENVIRONMENT "TEVIR_BUILD_DIR=${CMAKE_BINARY_DIR}")

# DDS Security (docs/security.md): a keystore from scripts/make-keystore, a secure tevir-server,
# and peers with good, missing and broken credentials, over loopback (needs openssl).
tevir_test(security_test
  SOURCES security/security_test.cc
  LIBS tevir_model tevir_dds tevir_clients
  LABELS "security;dds")
add_executable(outsider security/outsider.cc)
target_link_libraries(outsider PRIVATE tevir_clients CLI11::CLI11)
set_target_properties(outsider PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/tests)
tevir_warnings(outsider)
target_compile_definitions(security_test PRIVATE
  TEVIR_SERVER_BIN="$<TARGET_FILE:tevir-server>" TEVIR_SOURCE_DIR="${CMAKE_SOURCE_DIR}"
  TEVIR_OUTSIDER_BIN="$<TARGET_FILE:outsider>")
add_dependencies(security_test tevir-server outsider)

# The Python module's tests (pytest), when the module is built and pytest and numpy import.
if(TARGET tevir_python)
  execute_process(COMMAND ${TEVIR_PYTHON} -c "import pytest, numpy"
    RESULT_VARIABLE tevir_pytest_missing OUTPUT_QUIET ERROR_QUIET)
  if(tevir_pytest_missing)
    message(STATUS "tevir Python tests: not run (needs python3-pytest and python3-numpy)")
  else()
    # One ctest test per file, each with its own server (and bridge) on a private domain.
    foreach(case RewardClient:test_reward_client Env:test_env Wrapper:test_wrapper
        Examples:test_examples Gymnasium:test_gymnasium_path)
      string(REPLACE ":" ";" parts ${case})
      list(GET parts 0 name)
      list(GET parts 1 file)
      add_test(NAME PythonTest.${name}
        COMMAND ${TEVIR_PYTHON} -m pytest -q -p no:cacheprovider
          ${CMAKE_CURRENT_SOURCE_DIR}/clients/python/${file}.py)
      set_tests_properties(PythonTest.${name} PROPERTIES
        LABELS "dds;python" TIMEOUT 300
        ENVIRONMENT "PYTHONPATH=${CMAKE_BINARY_DIR}/python;TEVIR_SERVER_BIN=$<TARGET_FILE:tevir-server>;TEVIR_SIM_BIN=$<TARGET_FILE:tevir-sim>;TEVIR_SOURCE_DIR=${CMAKE_SOURCE_DIR}")
    endforeach()
    add_dependencies(tevir_python tevir-server tevir-sim)
  endif()
endif()
