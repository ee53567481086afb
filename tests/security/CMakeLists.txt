# CURVE keys, the ZAP allow-list and endpoint locality, over real ZeroMQ sockets on loopback.
add_executable(dca_security_tests curve_test.cpp)
target_link_libraries(dca_security_tests PRIVATE dca_common dca_test_support GTest::gtest_main)
# Every receive in the tests has its own deadline; the timeout is the backstop against a hang.
gtest_discover_tests(dca_security_tests
  DISCOVERY_TIMEOUT 60
  PROPERTIES LABELS security TIMEOUT 60)
