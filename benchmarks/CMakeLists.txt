# Benchmarks.
#
#   qp_replay     benchmarks/qp_replay.cpp, a plain executable (no Google
#                 Benchmark) that replays recorded QP sequences (*.qpseq)
#   escape_runs   benchmarks/escape_runs.cpp, a plain executable: seeded
#                 adversarial closed-loop runs; prints the fallback counts
#   bench_<name>  every benchmarks/bench_*.cpp, one Google Benchmark
#                 executable each (the file provides BENCHMARK_MAIN())
#   record_run.cpp  the step-QP recordings bench_qp replays (a library)
#
# Targets exist only for the files that exist, so a missing file never
# breaks the build. All see MPC_TEST_DATA_DIR (tests/data) for input data.

set(_data_dir "${PROJECT_SOURCE_DIR}/tests/data")

# Watch the directory so that adding a source file re-runs CMake.
file(GLOB _benchmark_sources CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/*.cpp")

function(mpc_benchmark_common target)
  target_link_libraries(${target} PRIVATE mpc::sim)
  target_compile_definitions(${target} PRIVATE MPC_TEST_DATA_DIR="${_data_dir}")
  mpc_set_warnings(${target})
endfunction()

if(EXISTS "${CMAKE_CURRENT_SOURCE_DIR}/qp_replay.cpp")
  add_executable(qp_replay qp_replay.cpp)
  mpc_benchmark_common(qp_replay)
endif()
if(EXISTS "${CMAKE_CURRENT_SOURCE_DIR}/escape_runs.cpp")
  add_executable(escape_runs escape_runs.cpp)
  mpc_benchmark_common(escape_runs)
endif()

file(GLOB MPC_BENCH_SOURCES CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/bench_*.cpp")
if(MPC_BENCH_SOURCES)
  find_package(benchmark 1.7 CONFIG REQUIRED)
  foreach(source IN LISTS MPC_BENCH_SOURCES)
    get_filename_component(name "${source}" NAME_WE)
    add_executable(${name} "${source}")
    target_link_libraries(${name} PRIVATE benchmark::benchmark)
    mpc_benchmark_common(${name})
  endforeach()
  # The QP recordings (record_run.cpp) are data, not timed code: -O1 there
  # saves a minute of compile time over -O3.
  if(TARGET bench_qp)
    add_library(mpc_bench_record STATIC record_run.cpp)
    target_link_libraries(mpc_bench_record PRIVATE benchmark::benchmark)
    mpc_benchmark_common(mpc_bench_record)
    target_compile_options(mpc_bench_record PRIVATE $<$<CONFIG:Release>:-O1>)
    target_link_libraries(bench_qp PRIVATE mpc_bench_record)
  endif()
endif()
