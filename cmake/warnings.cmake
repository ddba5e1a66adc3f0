# Warning flags for mpc's own compiled targets (tests, examples, benchmarks,
# the simulation harness, header checks). Never applied to the INTERFACE
# target and never written into CMAKE_CXX_FLAGS.

function(mpc_set_warnings target)
  if(MSVC)
    target_compile_options(${target} PRIVATE /W4 /permissive- /WX)
    return()
  endif()
  target_compile_options(${target} PRIVATE -Wall -Wextra -Wpedantic -Werror)
  # GCC 12's AVX-512 intrinsics headers self-initialise a dummy register
  # (`__m256d __Y = __Y;`), and -Wmaybe-uninitialized reports that as an error
  # in our code wherever Eigen vectorises with 512-bit packets, as it does under
  # -march=native on AVX-512 machines (GCC bug 105593, fixed in GCC 13).
  # -Wuninitialized reports the same register once inlined, and
  # -Waggressive-loop-optimizations a loop bound inside Eigen's GEMV that it
  # cannot prove non-negative for fixed sizes. None of them points at our code;
  # the sanitizer build and the tests cover what those warnings would.
  if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU" AND CMAKE_CXX_COMPILER_VERSION VERSION_LESS 13)
    target_compile_options(${target} PRIVATE -Wno-maybe-uninitialized -Wno-uninitialized
                                             -Wno-aggressive-loop-optimizations)
  endif()
endfunction()
