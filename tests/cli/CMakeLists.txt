# End-to-end tests of the real binaries, run as a user would run them.
add_executable(dca_cli_tests cli_test.cpp)
target_link_libraries(dca_cli_tests PRIVATE dca_master_lib dca_test_support GTest::gtest_main)
target_compile_definitions(dca_cli_tests PRIVATE
  DCA_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  DCA_MASTER_BINARY="$<TARGET_FILE:dca-master>"
  DCA_WORKER_BINARY="$<TARGET_FILE:dca-worker>")
add_dependencies(dca_cli_tests dca-master dca-worker)
gtest_discover_tests(dca_cli_tests DISCOVERY_TIMEOUT 60 PROPERTIES LABELS quick)
