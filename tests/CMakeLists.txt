# Catch2 (v2) tests and the package-consumer tests.
#
#   mpc_tests        tests/main.cpp + tests/test_*.cpp + tests/compiled_once.cpp
#   mpc_scalar_tests tests/main.cpp + tests/test_qp_kernels.cpp on Eigen's
#                    scalar paths (EIGEN_DONT_VECTORIZE)
#   mpc_alloc_tests  tests/main.cpp + tests/alloc_*.cpp + compiled_once.cpp, every object built
#                    with EIGEN_RUNTIME_NO_MALLOC (a separate binary: the
#                    macro changes Eigen's inline functions, so mixing it
#                    with ordinary objects would break the ODR) and without
#                    NDEBUG, since Eigen reports a forbidden allocation with
#                    eigen_assert. It links mpc::sim_no_malloc, the harness
#                    built the same way.
#
# Test files see MPC_TEST_DATA_DIR (absolute path of tests/data, no trailing
# slash) and can include helpers from tests/ with #include "name.hpp".

find_package(Catch2 2 CONFIG REQUIRED)
include(Catch)

file(GLOB MPC_TEST_SOURCES CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/test_*.cpp")
file(GLOB MPC_ALLOC_TEST_SOURCES CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/alloc_*.cpp")

set(MPC_TEST_TIMEOUT 600 CACHE STRING "Timeout in seconds of each test")
# The allocation tests prove a property of the optimised build; the sanitizer
# preset turns them off (the code paths they drive run in mpc_tests there).
option(MPC_BUILD_ALLOC_TESTS "Build mpc_alloc_tests (tests/alloc_*.cpp)" ON)
if(NOT MPC_BUILD_ALLOC_TESTS)
  set(MPC_ALLOC_TEST_SOURCES "")
endif()

# The planner fuzz replay instantiates six planners (the costliest file under
# the sanitizers); the sanitizer preset leaves it to the fuzz stage, which
# replays the same corpus and finds under ASan + UBSan.
option(MPC_BUILD_FUZZ_REPLAY "Build tests/test_planner_fuzz_replay.cpp into mpc_tests" ON)
if(NOT MPC_BUILD_FUZZ_REPLAY)
  list(FILTER MPC_TEST_SOURCES EXCLUDE REGEX "test_planner_fuzz_replay\\.cpp$")
endif()

# Catch2's main does not include Eigen, so one object serves both binaries.
if(MPC_TEST_SOURCES OR MPC_ALLOC_TEST_SOURCES)
  add_library(mpc_catch_main OBJECT main.cpp)
  target_link_libraries(mpc_catch_main PRIVATE Catch2::Catch2)
  mpc_set_warnings(mpc_catch_main)
  # Catch2's runner is not code under test: unoptimised and uninstrumented it
  # compiles in 17 s instead of 67 s under ASan + UBSan (the sanitizer
  # runtimes still come with the link line).
  target_compile_options(mpc_catch_main PRIVATE -O0 -fno-sanitize=all)
endif()

function(mpc_add_test_executable name sim_target prefix)
  add_executable(${name} ${ARGN} $<TARGET_OBJECTS:mpc_catch_main>)
  target_link_libraries(${name} PRIVATE mpc::mpc ${sim_target} Catch2::Catch2)
  target_include_directories(${name} PRIVATE "${CMAKE_CURRENT_SOURCE_DIR}")
  target_compile_definitions(${name} PRIVATE MPC_TEST_DATA_DIR="${CMAKE_CURRENT_SOURCE_DIR}/data")
  mpc_set_warnings(${name})
  # Release tests run at -O1: -O3 -march=native costs several times the
  # compile time of every planner instantiation, and the tests gain nothing
  # from it (the benchmarks and the example keep -O3).
  target_compile_options(${name} PRIVATE $<$<CONFIG:Release>:-O1>)
  catch_discover_tests(
    ${name}
    TEST_PREFIX "${prefix}"
    WORKING_DIRECTORY "${CMAKE_CURRENT_BINARY_DIR}"
    PROPERTIES TIMEOUT ${MPC_TEST_TIMEOUT} LABELS ${name})
endfunction()

# compiled_once.cpp: the planners and QP cores that the test files declare
# extern (compiled_once.hpp), compiled once per executable with its flags;
# listed first, so that the longest file starts first in a parallel build.
set(MPC_COMPILED_ONCE "${CMAKE_CURRENT_SOURCE_DIR}/compiled_once.cpp")

if(MPC_TEST_SOURCES)
  mpc_add_test_executable(mpc_tests mpc::sim "" ${MPC_COMPILED_ONCE} ${MPC_TEST_SOURCES})
  # test_status.cpp checks <mpc/version.hpp> against the project's version.
  target_compile_definitions(mpc_tests PRIVATE MPC_PROJECT_VERSION="${PROJECT_VERSION}")
  # test_example_cli.cpp reads the lemniscate example's JSON (the example's
  # path comes from examples/CMakeLists.txt).
  find_package(nlohmann_json 3 CONFIG QUIET)
  if(nlohmann_json_FOUND)
    target_link_libraries(mpc_tests PRIVATE nlohmann_json::nlohmann_json)
  endif()
endif()

# The QP kernels once more on Eigen's scalar paths (EIGEN_DONT_VECTORIZE),
# which a Cortex-M runs and which the solver's kernels replace by their own
# (no harness: its objects are built with SIMD, and mixing the two breaks the ODR).
if(MPC_TEST_SOURCES)
  mpc_add_test_executable(mpc_scalar_tests "" "scalar/"
                          "${CMAKE_CURRENT_SOURCE_DIR}/test_qp_kernels.cpp")
  target_compile_definitions(mpc_scalar_tests PRIVATE EIGEN_DONT_VECTORIZE)
endif()

if(MPC_ALLOC_TEST_SOURCES)
  # EIGEN_RUNTIME_NO_MALLOC and -UNDEBUG come with mpc::sim_no_malloc.
  mpc_add_test_executable(mpc_alloc_tests mpc::sim_no_malloc "alloc/" ${MPC_COMPILED_ONCE}
                          ${MPC_ALLOC_TEST_SOURCES})
endif()

# ---- Consume the package the way users do (tests/consumer/) ----
#
# Chain 1 (find_package): install this build tree into a scratch prefix,
# configure the consumer against it, build it, run it.
# Chain 2 (add_subdirectory): configure the consumer with this source tree
# added as a subdirectory, build it, run it.
# Each step is a CTest fixture of the next, so a failure names its step.

set(_consumer_src "${CMAKE_CURRENT_SOURCE_DIR}/consumer")
set(_consumer_root "${CMAKE_CURRENT_BINARY_DIR}/consumer")
set(_install_prefix "${_consumer_root}/prefix")
set(_consumer_common_args
    -G "${CMAKE_GENERATOR}"
    "-DCMAKE_CXX_COMPILER=${CMAKE_CXX_COMPILER}"
    "-DCMAKE_BUILD_TYPE=${CMAKE_BUILD_TYPE}")

# mpc_add_consumer_chain(<mode> <fixture-required-by-configure> <extra cmake args>...)
function(mpc_add_consumer_chain mode first_fixture)
  set(build_dir "${_consumer_root}/${mode}")
  add_test(NAME consumer.${mode}.configure
           COMMAND "${CMAKE_COMMAND}" --fresh -S "${_consumer_src}" -B "${build_dir}"
                   ${_consumer_common_args} ${ARGN})
  add_test(NAME consumer.${mode}.build
           COMMAND "${CMAKE_COMMAND}" --build "${build_dir}" --clean-first)
  add_test(NAME consumer.${mode}.run COMMAND "${build_dir}/app")

  set(configure_props FIXTURES_SETUP consumer_${mode}_configured)
  if(first_fixture)
    list(APPEND configure_props FIXTURES_REQUIRED ${first_fixture})
  endif()
  set_tests_properties(consumer.${mode}.configure PROPERTIES ${configure_props})
  set_tests_properties(consumer.${mode}.build PROPERTIES FIXTURES_REQUIRED consumer_${mode}_configured
                                                         FIXTURES_SETUP consumer_${mode}_built)
  set_tests_properties(consumer.${mode}.run PROPERTIES FIXTURES_REQUIRED consumer_${mode}_built)
  set_tests_properties(consumer.${mode}.configure consumer.${mode}.build consumer.${mode}.run
                       PROPERTIES LABELS consumer TIMEOUT ${MPC_TEST_TIMEOUT})
endfunction()

if(MPC_INSTALL)
  add_test(NAME consumer.install.clean
           COMMAND "${CMAKE_COMMAND}" -E rm -rf "${_install_prefix}")
  add_test(NAME consumer.install
           COMMAND "${CMAKE_COMMAND}" --install "${PROJECT_BINARY_DIR}" --prefix "${_install_prefix}")
  set_tests_properties(consumer.install.clean PROPERTIES FIXTURES_SETUP mpc_install_clean)
  set_tests_properties(consumer.install PROPERTIES FIXTURES_REQUIRED mpc_install_clean
                                                   FIXTURES_SETUP mpc_installed)
  set_tests_properties(consumer.install.clean consumer.install PROPERTIES LABELS consumer)
  mpc_add_consumer_chain(find_package mpc_installed "-DCMAKE_PREFIX_PATH=${_install_prefix}")
endif()
mpc_add_consumer_chain(add_subdirectory "" "-DMPC_CONSUMER_USE_SUBDIRECTORY=${PROJECT_SOURCE_DIR}")

# ---- The Python module's tests (tests/python/, pytest) ----
if(MPC_BUILD_PYTHON)
  add_test(NAME python.pytest
           COMMAND "${Python_EXECUTABLE}" -m pytest -q -p no:cacheprovider
                   "${CMAKE_CURRENT_SOURCE_DIR}/python")
  set_tests_properties(python.pytest PROPERTIES
                       LABELS python
                       ENVIRONMENT "PYTHONPATH=${PROJECT_BINARY_DIR}/python;MPC_SOURCE_DIR=${PROJECT_SOURCE_DIR};MPLBACKEND=Agg")
endif()
