# The host half of the MCU comparison: builds obstacle_trace, which runs
# ../obstacle_scenario.hpp in float and writes the per-step statuses and
# commands the MCU images check themselves against (../CMakeLists.txt).
#
# The comparison is bit for bit, so both sides must do the same float
# operations: Eigen's SIMD paths sum in another order than its scalar ones
# (EIGEN_DONT_VECTORIZE: the scalar paths, as on a Cortex-M), and neither
# side may fuse a multiply and an add implicitly (-ffp-contract=off, here in case of
# -march flags with FMA; the MCU build sets it too).
cmake_minimum_required(VERSION 3.25)
project(mpc_mcu_host LANGUAGES CXX)

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
set(CMAKE_CXX_FLAGS_RELEASE "-O2 -DNDEBUG")

add_executable(obstacle_trace obstacle_trace.cpp)
target_compile_features(obstacle_trace PRIVATE cxx_std_17)
get_filename_component(_default_include "${CMAKE_CURRENT_SOURCE_DIR}/../../../include" ABSOLUTE)
set(MPC_INCLUDE_DIR "${_default_include}" CACHE PATH "mpc headers (the repository's include/)")
target_include_directories(obstacle_trace PRIVATE "${CMAKE_CURRENT_SOURCE_DIR}/.." "${MPC_INCLUDE_DIR}")
target_link_libraries(obstacle_trace PRIVATE Eigen3::Eigen)
# The QP's kernels fuse their multiply-adds explicitly (std::fma) on targets
# with a fused multiply-add, as every Cortex-M image here has: the host does
# the same, in software if need be, and gets the same bits.
target_compile_definitions(obstacle_trace PRIVATE EIGEN_DONT_VECTORIZE MPC_FUSED_MULTIPLY_ADD)
target_compile_options(obstacle_trace PRIVATE -ffp-contract=off -Wall -Wextra -Wpedantic -Werror)
