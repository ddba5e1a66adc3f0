# Examples. A target exists only when its source file does.
#
#   lemniscate  examples/lemniscate.cpp: the paper's experiments
#               (mpc::sim, CLI11, nlohmann_json)
#   minimal     examples/minimal.cpp: the smallest integration example

# Watch the directory so that adding a source file re-runs CMake.
file(GLOB _example_sources CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/*.cpp")

if(EXISTS "${CMAKE_CURRENT_SOURCE_DIR}/lemniscate.cpp")
  find_package(CLI11 CONFIG REQUIRED)
  find_package(nlohmann_json 3 CONFIG REQUIRED)
  add_executable(lemniscate lemniscate.cpp)
  target_link_libraries(lemniscate PRIVATE mpc::sim CLI11::CLI11 nlohmann_json::nlohmann_json)
  mpc_set_warnings(lemniscate)
endif()

if(EXISTS "${CMAKE_CURRENT_SOURCE_DIR}/minimal.cpp")
  add_executable(minimal minimal.cpp)
  target_link_libraries(minimal PRIVATE mpc::sim)
  mpc_set_warnings(minimal)
endif()

# The CLI test (tests/test_example_cli.cpp) runs the example: give it the path
# and build the example first. (tests/ is configured before examples/.)
if(TARGET lemniscate AND TARGET mpc_tests)
  target_compile_definitions(mpc_tests PRIVATE MPC_LEMNISCATE_BINARY="$<TARGET_FILE:lemniscate>")
  add_dependencies(mpc_tests lemniscate)
endif()
