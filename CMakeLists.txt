cmake_minimum_required(VERSION 3.25)
# C is required: idlc generates C99 sources for the wire types.
project(tevir VERSION 0.1.0 LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_C_STANDARD 11)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE RelWithDebInfo CACHE STRING "" FORCE)
endif()

option(TEVIR_WERROR "Treat warnings as errors (on in CI)" OFF)
option(TEVIR_SANITIZE "Build with address,undefined sanitizers (targets without libtorch)" OFF)
option(TEVIR_BUILD_TESTS "Build the tests" ON)
option(TEVIR_FUZZ "Build the libFuzzer targets (clang; docs/fuzzing.md)" OFF)
if(TEVIR_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "TEVIR_FUZZ needs clang (scripts/fuzz sets CC=clang CXX=clang++)")
  endif()
  # Every library the targets link is instrumented for coverage, with address and
  # undefined-behaviour checks.
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
endif()

set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)
list(APPEND CMAKE_MODULE_PATH ${CMAKE_SOURCE_DIR}/cmake)
include(TevirWarnings)

find_package(CycloneDDS REQUIRED)
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(OpenCV REQUIRED COMPONENTS core imgproc imgcodecs)
find_package(yaml-cpp REQUIRED)
find_package(spdlog REQUIRED)
find_package(nlohmann_json REQUIRED)
find_package(CLI11 REQUIRED)
find_package(Threads REQUIRED)

add_compile_definitions(TEVIR_VERSION="${PROJECT_VERSION}")

# Every include is rooted at the repository root.
include_directories(${CMAKE_SOURCE_DIR})

add_subdirectory(idl)
add_subdirectory(reward_server)
add_subdirectory(sim_bridge)
add_subdirectory(clients)

if(TEVIR_BUILD_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
  add_subdirectory(tests)
endif()
