# The Python package `tevir` (docs/python.md): the extension `_tevir` (pybind11) and the pure
# Python parts (Env, RewardWrapper, spaces), built when Debian's python3-pybind11 and python3-dev
# are installed (scripts/install-deps installs them).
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
pybind11_add_module(tevir_python tevir_module.cc sim_binding.cc)
set_target_properties(tevir_python PROPERTIES OUTPUT_NAME _tevir
  LIBRARY_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/python/tevir)
target_link_libraries(tevir_python PRIVATE tevir_clients)
tevir_warnings(tevir_python)

# The package's Python files sit beside the extension, so PYTHONPATH=build/python imports it.
set(TEVIR_PY_FILES __init__.py env.py spaces.py wrapper.py)
foreach(f ${TEVIR_PY_FILES})
  configure_file(tevir/${f} ${CMAKE_BINARY_DIR}/python/tevir/${f} COPYONLY)
endforeach()

# One command installs the package where Debian's python3 finds it:
#   cmake --install build --component python   (into /usr/local/lib/python3.X/dist-packages)
set(TEVIR_PYTHON_INSTALL_DIR
  lib/python${Python3_VERSION_MAJOR}.${Python3_VERSION_MINOR}/dist-packages/tevir
  CACHE STRING "where `cmake --install --component python` puts the package, under the prefix")
install(TARGETS tevir_python LIBRARY DESTINATION ${TEVIR_PYTHON_INSTALL_DIR}
  COMPONENT python EXCLUDE_FROM_ALL)
list(TRANSFORM TEVIR_PY_FILES PREPEND tevir/)
install(FILES ${TEVIR_PY_FILES} DESTINATION ${TEVIR_PYTHON_INSTALL_DIR}
  COMPONENT python EXCLUDE_FROM_ALL)

# The interpreter, for the Python tests (tests/CMakeLists.txt).
set(TEVIR_PYTHON ${Python3_EXECUTABLE} CACHE INTERNAL "the Python the module is built for")
