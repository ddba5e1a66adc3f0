# CMake toolchain for Cortex-M4 with its single-precision FPU (STM32F4,
# MPS2 AN386): cmake -DCMAKE_TOOLCHAIN_FILE=cmake/toolchains/arm-none-eabi-cortex-m4f.cmake
# Hard-float ABI: float arguments travel in FPU registers, double is emulated.
set(MPC_MCU_CPU cortex-m4f)
set(MPC_MCU_CPU_FLAGS "-mcpu=cortex-m4 -mthumb -mfloat-abi=hard -mfpu=fpv4-sp-d16")
include("${CMAKE_CURRENT_LIST_DIR}/arm-none-eabi-common.cmake")
