# Master and real dca-worker processes over real ZeroMQ sockets on loopback.
add_executable(dca_integration_tests
  disk_full_test.cpp
  chaos_test.cpp
  distributed_test.cpp
  one_master_test.cpp
  resume_test.cpp
  budget_test.cpp
  dynamic_weights_test.cpp
  run_checks.cpp)
target_link_libraries(dca_integration_tests PRIVATE dca_master_lib dca_test_support GTest::gtest_main)
target_compile_definitions(dca_integration_tests PRIVATE
  DCA_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  DCA_MASTER_BINARY="$<TARGET_FILE:dca-master>"
  DCA_WORKER_BINARY="$<TARGET_FILE:dca-worker>"
  DCA_NO_FLOCK_LIBRARY="$<TARGET_FILE:no_flock>")
add_dependencies(dca_integration_tests dca-master dca-worker no_flock)
gtest_discover_tests(dca_integration_tests DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 300)
