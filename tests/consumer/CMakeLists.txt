# A tiny outside project that uses mpc the way integrators do. Driven by the
# consumer.* CTest tests in tests/CMakeLists.txt.
#
#   default:                              find_package(mpc CONFIG REQUIRED)
#   -DMPC_CONSUMER_USE_SUBDIRECTORY=<dir>: add_subdirectory(<dir> mpc)

cmake_minimum_required(VERSION 3.25)
project(mpc_consumer LANGUAGES CXX)

if(MPC_CONSUMER_USE_SUBDIRECTORY)
  add_subdirectory("${MPC_CONSUMER_USE_SUBDIRECTORY}" mpc)
else()
  find_package(mpc 0.1 CONFIG REQUIRED)
  message(STATUS "mpc ${mpc_VERSION} found in ${mpc_DIR}")
endif()

add_executable(app main.cpp)
target_link_libraries(app PRIVATE mpc::mpc)
# A strict, PX4-style consumer: our headers must not trip its warnings.
if(NOT MSVC)
  target_compile_options(app PRIVATE -Wall -Wextra -Wpedantic -Werror -fno-exceptions -fno-rtti)
endif()
