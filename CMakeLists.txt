cmake_minimum_required(VERSION 3.25)

project(
  mpc
  VERSION 0.1.0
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
