cmake_minimum_required(VERSION 3.25)

# The version is written once, in include/mpc/version.hpp.
file(STRINGS "${CMAKE_CURRENT_SOURCE_DIR}/include/mpc/version.hpp" mpc_version_lines
     REGEX "^#define MPC_VERSION_(MAJOR|MINOR|PATCH) [0-9]+$")
foreach(part MAJOR MINOR PATCH)
  string(REGEX REPLACE ".*#define MPC_VERSION_${part} ([0-9]+).*" "\\1" mpc_version_${part}
                       "${mpc_version_lines}")
endforeach()

project(
  mpc
  VERSION ${mpc_version_MAJOR}.${mpc_version_MINOR}.${mpc_version_PATCH}
  DESCRIPTION "Header-only model predictive control for quadcopters, with a bundled dense active-set QP solver"
  LANGUAGES CXX)

include(cmake/variables.cmake)

# ---- The library: header-only INTERFACE target ----

add_library(mpc INTERFACE)
add_library(mpc::mpc ALIAS mpc)
set_target_properties(mpc PROPERTIES EXPORT_NAME mpc)

target_compile_features(mpc INTERFACE cxx_std_17)
target_include_directories(
  mpc ${MPC_WARNING_GUARD}
  INTERFACE "$<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/include>"
            "$<INSTALL_INTERFACE:include>")

if(NOT TARGET Eigen3::Eigen)
  find_package(Eigen3 3.4 REQUIRED NO_MODULE)
endif()
target_link_libraries(mpc INTERFACE Eigen3::Eigen)

# ---- Install rules ----

if(MPC_INSTALL)
  include(cmake/install-rules.cmake)
endif()

# ---- Developer targets: simulation harness, tests, examples, benchmarks ----

include(cmake/dev-mode.cmake)
