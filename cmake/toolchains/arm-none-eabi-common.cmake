# Shared part of the arm-none-eabi toolchain files; the per-core files set
# MPC_MCU_CPU_FLAGS and MPC_MCU_CPU, then include this one.
#
# What it gives a bare-metal project: GCC for arm-none-eabi, newlib-nano
# (--specs=nano.specs), -O2 without exceptions or RTTI, and one section per
# function and object so that --gc-sections drops what is not called.
# It brings no system calls: a program provides its own (the example in
# examples/mcu/ has semihosting ones), or links --specs=rdimon.specs
# (semihosting) or --specs=nosys.specs (stubs) itself.

set(CMAKE_SYSTEM_NAME Generic)
set(CMAKE_SYSTEM_PROCESSOR arm)

set(CMAKE_C_COMPILER arm-none-eabi-gcc)
set(CMAKE_CXX_COMPILER arm-none-eabi-g++)
set(CMAKE_ASM_COMPILER arm-none-eabi-gcc)
set(CMAKE_OBJCOPY arm-none-eabi-objcopy CACHE FILEPATH "")
set(CMAKE_SIZE arm-none-eabi-size CACHE FILEPATH "")

# A test executable cannot link without a startup file and a linker script.
set(CMAKE_TRY_COMPILE_TARGET_TYPE STATIC_LIBRARY)

# These become the initial CMAKE_<LANG>_FLAGS: a -DCMAKE_CXX_FLAGS=... on the
# command line replaces them, core flags included, so add flags per target
# (or repeat MPC_MCU_CPU_FLAGS).
set(_mpc_mcu_common "${MPC_MCU_CPU_FLAGS} -O2 -ffunction-sections -fdata-sections")
set(CMAKE_C_FLAGS_INIT "${_mpc_mcu_common}")
set(CMAKE_CXX_FLAGS_INIT "${_mpc_mcu_common} -fno-exceptions -fno-rtti")
set(CMAKE_ASM_FLAGS_INIT "${MPC_MCU_CPU_FLAGS}")
set(CMAKE_EXE_LINKER_FLAGS_INIT "${MPC_MCU_CPU_FLAGS} --specs=nano.specs -Wl,--gc-sections")

# -O2 also in the build types (Debug: -Og). CMake appends its own -O3 to
# the *_INIT values, so the build-type flags are set as cache entries here,
# before the compiler modules would create them.
foreach(_lang C CXX ASM)
  set(CMAKE_${_lang}_FLAGS_RELEASE "-O2 -DNDEBUG" CACHE STRING "")
  set(CMAKE_${_lang}_FLAGS_RELWITHDEBINFO "-O2 -g -DNDEBUG" CACHE STRING "")
  set(CMAKE_${_lang}_FLAGS_MINSIZEREL "-Os -DNDEBUG" CACHE STRING "")
  set(CMAKE_${_lang}_FLAGS_DEBUG "-Og -g" CACHE STRING "")
endforeach()

# Libraries and headers come from the cross toolchain only; header-only
# host packages (Eigen) are added by path by the project.
set(CMAKE_FIND_ROOT_PATH_MODE_PROGRAM NEVER)
set(CMAKE_FIND_ROOT_PATH_MODE_LIBRARY ONLY)
set(CMAKE_FIND_ROOT_PATH_MODE_INCLUDE ONLY)
set(CMAKE_FIND_ROOT_PATH_MODE_PACKAGE ONLY)
