# dca-master serve: the server in process over the query fixtures (API, metrics, errors, many
# clients), and the real binaries beside a running search watched in headless Chromium.
add_executable(dca_serve_tests
  serve_test.cpp
  live_test.cpp
  ../query/fixture.cpp
  ../support/devtools.cpp
)
target_link_libraries(dca_serve_tests PRIVATE dca_master_lib dca_test_support GTest::gtest_main)
target_compile_definitions(dca_serve_tests PRIVATE
  DCA_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  DCA_MASTER_BINARY="$<TARGET_FILE:dca-master>"
  DCA_WORKER_BINARY="$<TARGET_FILE:dca-worker>"
  DCA_ARTIFACT_DIR="${CMAKE_BINARY_DIR}/artifacts")
add_dependencies(dca_serve_tests dca-master dca-worker)
gtest_discover_tests(dca_serve_tests DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 400)
