# The rcss runner: its parts, games against the fakes of tests/fakes, two workers sharing one
# machine, and real rcssserver games when one is installed (RCSSSERVER=path, or on PATH).
add_executable(dca_rcss_tests
  rcss_parts_test.cpp
  rcss_runner_test.cpp
  rcss_workers_test.cpp
  real_rcssserver_test.cpp
  rcss_test_support.cpp
  ${PROJECT_SOURCE_DIR}/tests/worker/fake_master.cpp
)
target_link_libraries(dca_rcss_tests PRIVATE dca_worker_lib dca_test_support GTest::gtest_main)
target_include_directories(dca_rcss_tests PRIVATE ${PROJECT_SOURCE_DIR})
target_compile_definitions(dca_rcss_tests PRIVATE
  DCA_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  DCA_WORKER_BINARY="$<TARGET_FILE:dca-worker>"
  DCA_MASTER_BINARY="$<TARGET_FILE:dca-master>"
  FAKE_RCSSSERVER="$<TARGET_FILE:fake_rcssserver>"
  FAKE_TEAM="$<TARGET_FILE:fake_team>")
add_dependencies(dca_rcss_tests dca-master dca-worker fake_rcssserver fake_team)
gtest_discover_tests(dca_rcss_tests DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 300)
