# Project-wide options. Everything that is only useful when developing mpc
# itself defaults to ON only when mpc is the top-level project, so that
# add_subdirectory(mpc) or FetchContent builds just the INTERFACE target.

option(MPC_BUILD_TESTS "Build the Catch2 tests" ${PROJECT_IS_TOP_LEVEL})
option(MPC_BUILD_EXAMPLES "Build the examples" ${PROJECT_IS_TOP_LEVEL})
option(MPC_BUILD_BENCHMARKS "Build the benchmarks and the QP replay tool" ${PROJECT_IS_TOP_LEVEL})
option(MPC_HEADER_CHECKS "Compile every public header on its own (strict and -fno-exceptions -fno-rtti)" ${MPC_BUILD_TESTS})
option(MPC_INSTALL "Generate the install rules for the header-only package" ${PROJECT_IS_TOP_LEVEL})

# When another project adds us with add_subdirectory, mark our include
# directory SYSTEM so that its warning flags do not apply to our headers.
# As the top-level project we want to see our own warnings.
if(PROJECT_IS_TOP_LEVEL)
  set(_mpc_system_default OFF)
else()
  set(_mpc_system_default ON)
endif()
option(MPC_INCLUDES_WITH_SYSTEM "Use SYSTEM for mpc's include directory when consumed by another project" ${_mpc_system_default})
unset(_mpc_system_default)

set(MPC_WARNING_GUARD "")
if(MPC_INCLUDES_WITH_SYSTEM)
  set(MPC_WARNING_GUARD SYSTEM)
endif()
