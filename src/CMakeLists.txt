# The simulation harness (plants, disturbances, scenarios, recorders) shared
# by tests, examples and benchmarks. Not part of the installed package.
#
# Every src/*.cpp is compiled into the static library mpc_sim (mpc::sim);
# headers are found as #include "name.hpp" through the public include
# directory src/. New files are picked up automatically (CONFIGURE_DEPENDS).
# While there are no .cpp files yet, mpc_sim is an INTERFACE library that
# only carries the include directory and mpc::mpc.

file(GLOB MPC_SIM_SOURCES CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/*.cpp")

# mpc_add_sim_library(<name> [NO_MALLOC])
# Builds one variant of the harness. NO_MALLOC: compiled with
# EIGEN_RUNTIME_NO_MALLOC and without NDEBUG, both PUBLIC, for the allocation
# tests (tests/alloc_*.cpp). That macro changes Eigen's inline functions, so
# every object in the allocation test binary must see it (ODR); and Eigen
# reports a forbidden allocation through eigen_assert, so NDEBUG is removed
# to keep the check alive in release builds too.
function(mpc_add_sim_library name)
  cmake_parse_arguments(PARSE_ARGV 1 arg "NO_MALLOC" "" "")
  set(sources ${MPC_SIM_SOURCES})
  if(arg_NO_MALLOC)
    # The allocation tests need only the .qpseq reader; compiling the whole
    # harness (three planners) a second time would double its build time.
    list(FILTER sources INCLUDE REGEX "/qpseq\\.cpp$")
  endif()
  if(sources)
    add_library(${name} STATIC ${sources})
    mpc_set_warnings(${name})
    set(scope PUBLIC)
  else()
    add_library(${name} INTERFACE)
    set(scope INTERFACE)
  endif()
  target_include_directories(${name} ${scope} "${CMAKE_CURRENT_SOURCE_DIR}")
  target_link_libraries(${name} ${scope} mpc::mpc)
  if(arg_NO_MALLOC)
    target_compile_definitions(${name} ${scope} EIGEN_RUNTIME_NO_MALLOC)
    target_compile_options(${name} ${scope} -UNDEBUG)
  endif()
endfunction()

mpc_add_sim_library(mpc_sim)
add_library(mpc::sim ALIAS mpc_sim)
# The Python module links it into a shared object.
if(MPC_SIM_SOURCES)
  set_target_properties(mpc_sim PROPERTIES POSITION_INDEPENDENT_CODE ON)
endif()

# Only built when something links it (mpc_alloc_tests).
mpc_add_sim_library(mpc_sim_no_malloc NO_MALLOC)
add_library(mpc::sim_no_malloc ALIAS mpc_sim_no_malloc)
if(MPC_SIM_SOURCES)
  set_target_properties(mpc_sim_no_malloc PROPERTIES EXCLUDE_FROM_ALL ON)
endif()
