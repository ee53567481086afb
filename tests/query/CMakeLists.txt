# The query commands (matches, status, export) against fixture databases built through the
# store's public API, in every format, with their exact output.
add_executable(dca_query_tests
  fixture.cpp
  estimate_test.cpp
  query_commands_test.cpp
  summaries_test.cpp
)
target_link_libraries(dca_query_tests PRIVATE dca_master_lib dca_test_support SQLite::SQLite3 GTest::gtest_main)
gtest_discover_tests(dca_query_tests DISCOVERY_TIMEOUT 60 PROPERTIES LABELS quick)
