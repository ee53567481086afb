# Benchmarks: programs, never part of the test run (docs/benchmarks.md). They build with the rest,
# so CI keeps them compiling under -Werror, but nothing runs them there.
add_library(dca_bench_support STATIC support.cpp floors.cpp)
target_link_libraries(dca_bench_support PUBLIC dca_master_lib dca_test_support)

set(DCA_BENCH_PATHS
  DCA_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  DCA_MASTER_BINARY="$<TARGET_FILE:dca-master>"
  DCA_WORKER_BINARY="$<TARGET_FILE:dca-worker>"
  DCA_TIMED_EXEC_BINARY="$<TARGET_FILE:dca-bench-timed-exec>")
# The rcss runner's fakes are built with the tests.
if(TARGET fake_rcssserver)
  list(APPEND DCA_BENCH_PATHS DCA_FAKE_RCSSSERVER="$<TARGET_FILE:fake_rcssserver>"
    DCA_FAKE_TEAM="$<TARGET_FILE:fake_team>")
else()
  list(APPEND DCA_BENCH_PATHS DCA_FAKE_RCSSSERVER="" DCA_FAKE_TEAM="")
endif()

add_executable(dca-bench-timed-exec timed_exec.cpp)

foreach(name throughput scale worker_overhead utilisation serve)
  string(REPLACE "_" "-" binary "dca-bench-${name}")
  add_executable(${binary} ${name}.cpp)
  target_link_libraries(${binary} PRIVATE dca_bench_support CLI11::CLI11)
  target_compile_definitions(${binary} PRIVATE ${DCA_BENCH_PATHS})
  add_dependencies(${binary} dca-master dca-worker dca-bench-timed-exec)
endforeach()

# The search-efficiency benchmark runs its searches in process: on the surrogate, or on a game
# program (dca-bench-landscape-game) for the families the surrogate cannot express.
add_executable(dca-bench-landscape-game programs/landscape_game.cpp)
target_link_libraries(dca-bench-landscape-game PRIVATE dca_common)
add_library(dca_bench_landscapes STATIC landscape.cpp)
target_link_libraries(dca_bench_landscapes PUBLIC dca_master_lib dca_process)
add_dependencies(dca_bench_landscapes dca-bench-landscape-game)
add_executable(dca-bench-search search_efficiency.cpp searches.cpp)
add_executable(dca-bench-sprt sprt_errors.cpp)
# What the opponents' weights buy on the intransitive family (docs/benchmarks.md "Dynamic Nash
# weights").
add_executable(dca-bench-weights weights.cpp searches.cpp)
foreach(binary dca-bench-search dca-bench-sprt dca-bench-weights)
  target_link_libraries(${binary} PRIVATE dca_bench_landscapes dca_bench_support CLI11::CLI11)
  target_compile_definitions(${binary} PRIVATE
    DCA_LANDSCAPE_GAME_BINARY="$<TARGET_FILE:dca-bench-landscape-game>")
endforeach()
add_executable(dca-bench-outliers outliers.cpp)
target_link_libraries(dca-bench-outliers PRIVATE dca_bench_support CLI11::CLI11)

# The process kind's throughput: game programs against the built-in surrogate.
add_executable(dca-bench-echo-game programs/echo_game.cpp)
add_executable(dca-bench-process process_games.cpp)
target_link_libraries(dca-bench-process PRIVATE dca_bench_support dca_process CLI11::CLI11)
target_compile_definitions(dca-bench-process PRIVATE ${DCA_BENCH_PATHS}
  DCA_ECHO_GAME_BINARY="$<TARGET_FILE:dca-bench-echo-game>")
add_dependencies(dca-bench-process dca-worker dca-bench-echo-game)
