# dca-master report: unit tests of its parts, and the real page rendered in headless Chromium.
add_executable(dca_report_tests
  report_test.cpp
  browser_test.cpp
  ../support/devtools.cpp
)
target_link_libraries(dca_report_tests PRIVATE dca_master_lib dca_test_support GTest::gtest_main)
target_compile_definitions(dca_report_tests PRIVATE
  DCA_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  DCA_MASTER_BINARY="$<TARGET_FILE:dca-master>"
  DCA_WORKER_BINARY="$<TARGET_FILE:dca-worker>"
  DCA_ARTIFACT_DIR="${CMAKE_BINARY_DIR}/artifacts")
add_dependencies(dca_report_tests dca-master dca-worker)
# Chromium takes a few seconds to start; each browser test starts it twice.
gtest_discover_tests(dca_report_tests DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 300)
