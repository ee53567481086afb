# Batch evaluation and tournaments: the Nash solver on matrices with known equilibria, the
# table and tournament outputs against fixture databases in every format, and the commands
# end to end on the surrogate (known strengths, resume after kill -9, CLI errors).
add_executable(dca_batch_tests
  batch_commands_test.cpp
  batch_end_to_end_test.cpp
  nash_test.cpp)
target_link_libraries(dca_batch_tests PRIVATE dca_master_lib dca_test_support GTest::gtest_main)
target_compile_definitions(dca_batch_tests PRIVATE
  DCA_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  DCA_MASTER_BINARY="$<TARGET_FILE:dca-master>"
  DCA_WORKER_BINARY="$<TARGET_FILE:dca-worker>")
add_dependencies(dca_batch_tests dca-master dca-worker)
gtest_discover_tests(dca_batch_tests DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 300)
