# Test doubles for the rcss runner's tests (tests/rcss): rcssserver at the process and protocol
# level, and a team of minimal players that also plays real rcssserver games.
add_executable(fake_rcssserver fake_rcssserver.cpp)
add_executable(fake_team fake_team.cpp)
# A file system without working locks, for the master's lock (tests/integration/one_master_test).
add_library(no_flock SHARED no_flock.cpp)
