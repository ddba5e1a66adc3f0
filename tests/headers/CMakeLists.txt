# Header self-containment check (a build check, not a CTest test).
#
# For every header under include/mpc/ (including qp/ and detail/) a
# translation unit that includes only that header is generated, and all of
# them are compiled twice:
#   mpc_header_checks_strict    -Wall -Wextra -Wpedantic -Werror
#   mpc_header_checks_noexcept  the same plus -fno-exceptions -fno-rtti
# Both are part of the default build; `make mpc_header_checks` builds just
# these. Adding or removing a header re-runs the glob (CONFIGURE_DEPENDS).
#
# Only *.hpp and *.h are checked: a *.hxx/*.ipp definitions file is meant to
# be included at the end of its .hpp, not on its own.

set(_include_root "${PROJECT_SOURCE_DIR}/include")
file(GLOB_RECURSE MPC_PUBLIC_HEADERS CONFIGURE_DEPENDS
     RELATIVE "${_include_root}"
     "${_include_root}/mpc/*.hpp" "${_include_root}/mpc/*.h")
list(SORT MPC_PUBLIC_HEADERS)

add_custom_target(mpc_header_checks)

if(NOT MPC_PUBLIC_HEADERS)
  return()
endif()

set(_generated_sources "")
foreach(header IN LISTS MPC_PUBLIC_HEADERS)
  string(MAKE_C_IDENTIFIER "${header}" stem)
  set(source "${CMAKE_CURRENT_BINARY_DIR}/generated/${stem}.cpp")
  # file(CONFIGURE) rewrites only on change, so reconfiguring does not
  # trigger a rebuild of every check.
  file(CONFIGURE OUTPUT "${source}"
       CONTENT "// Generated: checks that <${header}> compiles on its own.\n#include <${header}>\n")
  list(APPEND _generated_sources "${source}")
endforeach()

# Remove generated files of headers that no longer exist.
file(GLOB _stale "${CMAKE_CURRENT_BINARY_DIR}/generated/*.cpp")
list(REMOVE_ITEM _stale ${_generated_sources})
if(_stale)
  file(REMOVE ${_stale})
endif()

add_library(mpc_header_checks_strict OBJECT ${_generated_sources})
target_link_libraries(mpc_header_checks_strict PRIVATE mpc::mpc)
mpc_set_warnings(mpc_header_checks_strict)

add_library(mpc_header_checks_noexcept OBJECT ${_generated_sources})
target_link_libraries(mpc_header_checks_noexcept PRIVATE mpc::mpc)
mpc_set_warnings(mpc_header_checks_noexcept)
target_compile_options(mpc_header_checks_noexcept PRIVATE -fno-exceptions -fno-rtti)

add_dependencies(mpc_header_checks mpc_header_checks_strict mpc_header_checks_noexcept)

# A float planner and the attitude map, instantiated, stepped and run under
# -fno-exceptions -fno-rtti (a CTest test, label headers).
add_executable(mpc_flight_noexcept flight_noexcept.cpp)
target_link_libraries(mpc_flight_noexcept PRIVATE mpc::mpc)
mpc_set_warnings(mpc_flight_noexcept)
target_compile_options(mpc_flight_noexcept PRIVATE -fno-exceptions -fno-rtti)
add_test(NAME headers.flight_noexcept COMMAND mpc_flight_noexcept)
set_tests_properties(headers.flight_noexcept PROPERTIES LABELS headers)

# -ffast-math would remove every NaN guard: the headers refuse to compile.
add_test(NAME headers.fast_math_refused
         COMMAND "${CMAKE_CXX_COMPILER}" -std=c++17 -ffast-math -fsyntax-only
                 -I "${PROJECT_SOURCE_DIR}/include" -isystem "${EIGEN3_INCLUDE_DIR}"
                 -x c++ "${PROJECT_SOURCE_DIR}/include/mpc/mpc.hpp")
set_tests_properties(headers.fast_math_refused PROPERTIES
                     LABELS headers PASS_REGULAR_EXPRESSION "needs IEEE NaN/Inf semantics")

# The solver alone: only include/mpc/qp/ and Eigen on the include path.
add_test(NAME headers.qp_standalone
         COMMAND "${CMAKE_COMMAND}" "-DSOURCE=${PROJECT_SOURCE_DIR}/include/mpc/qp"
                 "-DWORK=${CMAKE_CURRENT_BINARY_DIR}/qp_standalone" "-DCXX=${CMAKE_CXX_COMPILER}"
                 "-DEIGEN=${EIGEN3_INCLUDE_DIR}" -P "${CMAKE_CURRENT_SOURCE_DIR}/qp_standalone.cmake")
set_tests_properties(headers.qp_standalone PROPERTIES LABELS headers)

# The umbrella is the control loop's header: the calibration fits, which
# allocate, stay out of it (the compiler's include trace must not name them).
add_test(NAME headers.umbrella_without_calibration
         COMMAND "${CMAKE_CXX_COMPILER}" -std=c++17 -H -fsyntax-only
                 -I "${PROJECT_SOURCE_DIR}/include" -isystem "${EIGEN3_INCLUDE_DIR}"
                 -x c++ "${PROJECT_SOURCE_DIR}/include/mpc/mpc.hpp")
set_tests_properties(headers.umbrella_without_calibration PROPERTIES
                     LABELS headers FAIL_REGULAR_EXPRESSION "attitude_(calibration|fit)\\.hpp")
