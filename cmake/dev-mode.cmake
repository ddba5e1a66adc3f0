# Targets used to develop mpc itself. Included from the top-level
# CMakeLists.txt; each part has its own option (see cmake/variables.cmake).

include("${CMAKE_CURRENT_LIST_DIR}/warnings.cmake")

# The simulation harness (src/) is shared by tests, examples and benchmarks.
# It is never installed.
if(MPC_BUILD_TESTS OR MPC_BUILD_EXAMPLES OR MPC_BUILD_BENCHMARKS)
  add_subdirectory(src)
endif()

# The Python module (src/python/): on when Debian's interpreter, its headers
# and pybind11 are found.
if(PROJECT_IS_TOP_LEVEL)
  if(NOT DEFINED Python_EXECUTABLE AND EXISTS /usr/bin/python3)
    set(Python_EXECUTABLE /usr/bin/python3)  # Debian's, whose packages pytest and NumPy are
  endif()
  find_package(Python 3.7 COMPONENTS Interpreter Development.Module QUIET)
  set(PYBIND11_FINDPYTHON ON)
  find_package(pybind11 2.6 CONFIG QUIET)
endif()
if(PROJECT_IS_TOP_LEVEL AND Python_FOUND AND pybind11_FOUND)
  set(_mpc_python_default ON)
else()
  set(_mpc_python_default OFF)
endif()
option(MPC_BUILD_PYTHON "Build the Python module mpc (pybind11)" ${_mpc_python_default})
if(MPC_BUILD_PYTHON AND NOT (MPC_BUILD_TESTS OR MPC_BUILD_EXAMPLES OR MPC_BUILD_BENCHMARKS))
  add_subdirectory(src)
endif()
if(MPC_BUILD_PYTHON)
  add_subdirectory(src/python)
endif()

if(MPC_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()

if(MPC_HEADER_CHECKS)
  add_subdirectory(tests/headers)
endif()

if(MPC_BUILD_EXAMPLES)
  add_subdirectory(examples)
endif()

if(MPC_BUILD_BENCHMARKS)
  add_subdirectory(benchmarks)
endif()
