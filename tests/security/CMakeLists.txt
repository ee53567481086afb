# CURVE keys, the ZAP allow-list and endpoint locality, over real ZeroMQ sockets on loopback.
add_executable(dca_security_tests curve_test.cpp)
target_link_libraries(dca_security_tests PRIVATE dca_common dca_test_support GTest::gtest_main)
# Every receive in the tests has its own deadline; the timeout is the backstop against a hang.
gtest_discover_tests(dca_security_tests
  DISCOVERY_TIMEOUT 60
  PROPERTIES LABELS security TIMEOUT 60)

# A second Unix user against a run, its database and its dashboard: real accounts (useradd),
# real processes. Needs root to make the account; skipped otherwise.
add_executable(dca_other_user_tests other_user_test.cpp)
target_link_libraries(dca_other_user_tests PRIVATE dca_master_lib dca_test_support
                      GTest::gtest_main)
target_compile_definitions(dca_other_user_tests PRIVATE
  DCA_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  DCA_MASTER_BINARY="$<TARGET_FILE:dca-master>"
  DCA_WORKER_BINARY="$<TARGET_FILE:dca-worker>")
add_dependencies(dca_other_user_tests dca-master dca-worker)
gtest_discover_tests(dca_other_user_tests
  DISCOVERY_TIMEOUT 60
  PROPERTIES LABELS security TIMEOUT 300 RUN_SERIAL TRUE)
