# The Python module `tevir` (docs/python.md), built when Debian's python3-pybind11 and
# python3-dev are installed (scripts/install-deps installs them).
set(PYBIND11_FINDPYTHON ON)
# Debian's interpreter, whose packages (numpy, pytest, torch) the module and its tests use,
# rather than whichever python3 comes first on the PATH (a pyenv shim, say).
if(NOT Python3_EXECUTABLE AND EXISTS /usr/bin/python3)
  set(Python3_EXECUTABLE /usr/bin/python3)
endif()
find_package(Python3 COMPONENTS Interpreter Development.Module)
find_package(pybind11 CONFIG QUIET)
if(NOT pybind11_FOUND OR NOT Python3_FOUND)
  message(STATUS "tevir Python module: not built (needs python3-pybind11 and python3-dev)")
  return()
endif()

# A shared module holds only position-independent code, so the libraries it takes are built so.
set_target_properties(tevir_clients tevir_model tevir_core tevir_dds
  PROPERTIES POSITION_INDEPENDENT_CODE ON)
pybind11_add_module(tevir_python tevir_module.cc)
set_target_properties(tevir_python PROPERTIES OUTPUT_NAME tevir
  LIBRARY_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/python)
target_link_libraries(tevir_python PRIVATE tevir_clients)
tevir_warnings(tevir_python)

# The interpreter, for the Python tests (tests/CMakeLists.txt).
set(TEVIR_PYTHON ${Python3_EXECUTABLE} CACHE INTERNAL "the Python the module is built for")
