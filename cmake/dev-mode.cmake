# Targets used to develop mpc itself. Included from the top-level
# CMakeLists.txt; each part has its own option (see cmake/variables.cmake).

include("${CMAKE_CURRENT_LIST_DIR}/warnings.cmake")

# The simulation harness (src/) is shared by tests, examples and benchmarks.
# It is never installed.
if(MPC_BUILD_TESTS OR MPC_BUILD_EXAMPLES OR MPC_BUILD_BENCHMARKS)
  add_subdirectory(src)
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
