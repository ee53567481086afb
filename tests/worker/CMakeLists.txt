# The real dca-worker binary against a fake master (a ROUTER socket in the test) on loopback.
add_executable(dca_worker_tests
  ../rcss/rcss_test_support.cpp
  fake_master.cpp
  worker_test.cpp
)
target_link_libraries(dca_worker_tests PRIVATE dca_worker_lib dca_test_support GTest::gtest_main)
target_include_directories(dca_worker_tests PRIVATE ${PROJECT_SOURCE_DIR})
target_compile_definitions(dca_worker_tests PRIVATE
  DCA_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  DCA_WORKER_BINARY="$<TARGET_FILE:dca-worker>"
  FAKE_RCSSSERVER="$<TARGET_FILE:fake_rcssserver>"
  FAKE_TEAM="$<TARGET_FILE:fake_team>")
# fake_rcssserver and fake_team: the cancel tests end real-game processes.
add_dependencies(dca_worker_tests dca-worker fake_rcssserver fake_team)
gtest_discover_tests(dca_worker_tests DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 60)
