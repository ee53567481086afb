# The process kind: game programs (real child processes speaking JSON lines), and runs of the
# real dca-master and dca-worker through them.
add_executable(dca_process_tests game_program_test.cpp process_runs_test.cpp)
target_link_libraries(dca_process_tests PRIVATE dca_master_lib dca_process dca_test_support
                                                GTest::gtest_main)
target_compile_definitions(dca_process_tests PRIVATE
  DCA_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  DCA_MASTER_BINARY="$<TARGET_FILE:dca-master>"
  DCA_WORKER_BINARY="$<TARGET_FILE:dca-worker>")
add_dependencies(dca_process_tests dca-master dca-worker)
gtest_discover_tests(dca_process_tests DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 300)

# The search benchmark's landscape program (bench/programs/landscape_game.cpp) through the same
# runner: its truth against its own games, its optimum, its common random numbers.
if(DCA_BUILD_BENCH)
  add_executable(dca_landscape_program_tests landscape_program_test.cpp)
  target_link_libraries(dca_landscape_program_tests PRIVATE dca_process GTest::gtest_main)
  target_compile_definitions(dca_landscape_program_tests PRIVATE
    DCA_LANDSCAPE_GAME_BINARY="$<TARGET_FILE:dca-bench-landscape-game>")
  add_dependencies(dca_landscape_program_tests dca-bench-landscape-game)
  gtest_discover_tests(dca_landscape_program_tests DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 300)
endif()
