# CMake toolchain for Cortex-M7 with the double-precision FPU (STM32F7/H7
# "FPv5-D16", MPS2 AN500):
# cmake -DCMAKE_TOOLCHAIN_FILE=cmake/toolchains/arm-none-eabi-cortex-m7.cmake
set(MPC_MCU_CPU cortex-m7)
set(MPC_MCU_CPU_FLAGS "-mcpu=cortex-m7 -mthumb -mfloat-abi=hard -mfpu=fpv5-d16")
include("${CMAKE_CURRENT_LIST_DIR}/arm-none-eabi-common.cmake")
