include(GoogleTest)

add_executable(dca_unit_tests
  unit/broker_test.cpp
  unit/config_test.cpp
  unit/constraint_test.cpp
  unit/design_point_test.cpp
  unit/fitness_model_test.cpp
  unit/outliers_test.cpp
  unit/phase1_test.cpp
  unit/phase2_test.cpp
  unit/poison_test.cpp
  unit/query_test.cpp
  unit/rooms_test.cpp
  unit/secret_tokens_test.cpp
  unit/sequential_test.cpp
  unit/sequential_search_test.cpp
  unit/budget_search_test.cpp
  unit/statistics_test.cpp
  unit/store_test.cpp
  unit/surrogate_test.cpp
  unit/wire_test.cpp
)
target_link_libraries(dca_unit_tests PRIVATE dca_master_lib dca_test_support GTest::gtest_main)
target_compile_definitions(dca_unit_tests PRIVATE
  DCA_SOURCE_DIR="${PROJECT_SOURCE_DIR}" DCA_ROOMS_FILE="${PROJECT_BINARY_DIR}/rooms.txt")
# The quick tier (`ctest -L quick`, about a minute): unit, query and command-line tests.
gtest_discover_tests(dca_unit_tests DISCOVERY_TIMEOUT 60 PROPERTIES LABELS quick)

# The tag of the container images this build tree's tests make (tests/docker) and use
# (tests/slurm): a tree of its own, so that two trees on one machine never test each other's.
string(SHA1 DCA_TREE_HASH "${PROJECT_BINARY_DIR}")
string(SUBSTRING "${DCA_TREE_HASH}" 0 10 DCA_TREE_HASH)
set(DCA_IMAGE_TAG "test-${DCA_TREE_HASH}")

add_subdirectory(cli)
add_subdirectory(integration)
foreach(dir security worker fuzz query report serve fakes rcss slurm docker batch process)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${dir}/CMakeLists.txt)
    add_subdirectory(${dir})
  endif()
endforeach()
