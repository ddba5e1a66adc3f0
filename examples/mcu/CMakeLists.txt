# Bare-metal images of the obstacle run, one per board and horizon. A
# project of its own, configured with one of the arm-none-eabi toolchain
# files; cmake/run-mcu.sh builds and runs everything. By hand:
#
#   cmake -S examples/mcu/host -B build/mcu/host && cmake --build build/mcu/host
#   build/mcu/host/obstacle_trace 10 build/mcu/trace/n10/host_trace.hpp   # and 20
#   cmake -S examples/mcu -B build/mcu/cortex-m4f \
#         -DCMAKE_TOOLCHAIN_FILE=cmake/toolchains/arm-none-eabi-cortex-m4f.cmake \
#         -DMCU_HOST_TRACE_DIR=build/mcu/trace
#   cmake --build build/mcu/cortex-m4f
#
# Boards per core (MCU_BOARDS overrides):
#   cortex-m4f  stm32f405       STM32F405 memory map, for the chip (not run)
#               netduinoplus2   the same map with the CCM moved where QEMU has RAM
#               mps2-an386      QEMU -M mps2-an386
#   cortex-m7   mps2-an500      QEMU -M mps2-an500
cmake_minimum_required(VERSION 3.25)
project(mpc_mcu LANGUAGES C CXX)

if(NOT CMAKE_CROSSCOMPILING OR NOT DEFINED MPC_MCU_CPU)
  message(FATAL_ERROR "mcu: configure with -DCMAKE_TOOLCHAIN_FILE="
          "cmake/toolchains/arm-none-eabi-cortex-m4f.cmake (or -cortex-m7.cmake)")
endif()
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)  # -O2 -DNDEBUG
endif()

set(MCU_HOST_TRACE_DIR "" CACHE PATH
    "directory holding n<N>/host_trace.hpp, written by host/obstacle_trace")
set(MCU_HORIZONS "10;20" CACHE STRING "horizons N to build")
set(EIGEN3_INCLUDE_DIR "/usr/include/eigen3" CACHE PATH "Eigen 3.4 headers")
# ON: no fused multiply-adds in the run's code, as on the host, so that the
# two compute the same bits and a status mismatch means a real difference
# (README.md). OFF: GCC's default contraction, for the production cost.
option(MCU_EXACT_FLOAT "compile the run with -ffp-contract=off (bit-exact with the host)" ON)
if(MPC_MCU_CPU STREQUAL "cortex-m4f")
  set(_default_boards stm32f405 netduinoplus2 mps2-an386)
elseif(MPC_MCU_CPU STREQUAL "cortex-m7")
  set(_default_boards mps2-an500)
else()
  message(FATAL_ERROR "mcu: no boards for core ${MPC_MCU_CPU}")
endif()
set(MCU_BOARDS "${_default_boards}" CACHE STRING "boards to link images for")

if(NOT EXISTS "${EIGEN3_INCLUDE_DIR}/Eigen/Core")
  message(FATAL_ERROR "mcu: no Eigen in EIGEN3_INCLUDE_DIR=${EIGEN3_INCLUDE_DIR}")
endif()
get_filename_component(_trace_dir "${MCU_HOST_TRACE_DIR}" ABSOLUTE BASE_DIR "${CMAKE_BINARY_DIR}")
foreach(n IN LISTS MCU_HORIZONS)
  if(NOT MCU_HOST_TRACE_DIR OR NOT EXISTS "${_trace_dir}/n${n}/host_trace.hpp")
    message(FATAL_ERROR "mcu: no host trace for N = ${n} in MCU_HOST_TRACE_DIR="
            "'${MCU_HOST_TRACE_DIR}'; run host/obstacle_trace first (see the top of this file)")
  endif()
endforeach()

get_filename_component(_default_include "${CMAKE_CURRENT_SOURCE_DIR}/../../include" ABSOLUTE)
set(MPC_INCLUDE_DIR "${_default_include}" CACHE PATH "mpc headers (the repository's include/)")
set(_mpc_include "${MPC_INCLUDE_DIR}")
set(_ld_dir "${CMAKE_CURRENT_SOURCE_DIR}/ld")

# Our files get the strict warnings; Eigen is a system header.
set(_warnings -Wall -Wextra -Wpedantic -Werror)
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)

# Start-up, system calls, semihosting and the tick counter: board-independent.
add_library(mcu_runtime OBJECT startup.cpp runtime.cpp semihosting.cpp timer.cpp)
target_compile_options(mcu_runtime PRIVATE ${_warnings} -fno-threadsafe-statics)

# The run itself, once per horizon, shared by the boards of this core.
foreach(n IN LISTS MCU_HORIZONS)
  add_library(mcu_obstacle_n${n} OBJECT main.cpp)
  target_compile_definitions(mcu_obstacle_n${n} PRIVATE MCU_HORIZON=${n})
  target_include_directories(mcu_obstacle_n${n} PRIVATE
    "${CMAKE_CURRENT_SOURCE_DIR}" "${_trace_dir}/n${n}" "${_mpc_include}")
  target_include_directories(mcu_obstacle_n${n} SYSTEM PRIVATE "${EIGEN3_INCLUDE_DIR}")
  target_compile_options(mcu_obstacle_n${n} PRIVATE ${_warnings} -fno-threadsafe-statics)
  if(MCU_EXACT_FLOAT)
    target_compile_options(mcu_obstacle_n${n} PRIVATE -ffp-contract=off)
  endif()
endforeach()

# name -> linker script, extra link options, SysTick clock (the core clock
# QEMU gives the machine; main.cpp checks it against a counted loop).
function(mcu_board_settings board out_script out_link out_hz)
  if(board STREQUAL "stm32f405")
    set(script stm32f405.ld)
    set(link "")
    set(hz 168000000)
  elseif(board STREQUAL "netduinoplus2")
    set(script stm32f405.ld)
    set(link "-Wl,--defsym=__ccm_origin=0x20020000")
    set(hz 168000000)
  elseif(board STREQUAL "mps2-an386" OR board STREQUAL "mps2-an500")
    set(script mps2.ld)
    set(link "")
    set(hz 25000000)
  else()
    message(FATAL_ERROR "mcu: unknown board ${board}")
  endif()
  set(${out_script} "${script}" PARENT_SCOPE)
  set(${out_link} "${link}" PARENT_SCOPE)
  set(${out_hz} "${hz}" PARENT_SCOPE)
endfunction()

set(_wrapped malloc calloc realloc memalign aligned_alloc)
list(TRANSFORM _wrapped PREPEND "-Wl,--wrap=" OUTPUT_VARIABLE _wrap_options)

foreach(board IN LISTS MCU_BOARDS)
  mcu_board_settings(${board} script link hz)
  foreach(n IN LISTS MCU_HORIZONS)
    set(image obstacle-${board}-n${n})
    add_executable(${image} board.cpp
      $<TARGET_OBJECTS:mcu_runtime> $<TARGET_OBJECTS:mcu_obstacle_n${n}>)
    set_target_properties(${image} PROPERTIES SUFFIX ".elf")
    target_compile_definitions(${image} PRIVATE
      MCU_BOARD_NAME="${board}" MCU_CORE_HZ=${hz}u)
    target_compile_options(${image} PRIVATE ${_warnings})
    target_link_options(${image} PRIVATE
      -nostartfiles "-L${_ld_dir}" "-T${_ld_dir}/${script}" ${link} ${_wrap_options}
      "-Wl,-Map=${CMAKE_CURRENT_BINARY_DIR}/${image}.map" -Wl,--print-memory-usage)
    set_property(TARGET ${image} APPEND PROPERTY LINK_DEPENDS
      "${_ld_dir}/${script}" "${_ld_dir}/sections.ld")
  endforeach()
endforeach()
