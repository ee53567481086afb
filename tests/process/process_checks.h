// What the process kind's tests share: the fake game program, and whether its processes run.
#pragma once

#include <signal.h>
#include <sys/types.h>

#include <sstream>
#include <string>
#include <vector>

#include "tests/support/process.h"

namespace dca::process_testing {

inline const std::string kSource = DCA_SOURCE_DIR;
inline const std::string kFakeGame = kSource + "/tests/process/fake_game.py";
inline const std::string kSurrogateGame = kSource + "/examples/process/surrogate_game.py";

// The fake's command: python3 fake_game.py MODE STATE_DIR (tests/process/fake_game.py).
inline std::vector<std::string> FakeCommand(const std::string& mode, const std::string& state) {
  return {"python3", kFakeGame, mode, state};
}

// The pids of every start of the fake, from STATE_DIR/pids.
inline std::vector<pid_t> StartedPrograms(const std::string& state) {
  std::istringstream in(testing::ReadFile(state + "/pids"));
  std::vector<pid_t> pids;
  for (long pid; in >> pid;) {
    pids.push_back(static_cast<pid_t>(pid));
  }
  return pids;
}

// True while `pid` runs a program of the fake (a zombie or a reused pid does not count).
inline bool FakeRuns(pid_t pid) {
  const std::string stat = testing::ReadFile("/proc/" + std::to_string(pid) + "/stat");
  const size_t close = stat.rfind(')');
  if (close == std::string::npos || close + 2 >= stat.size() || stat[close + 2] == 'Z') {
    return false;
  }
  return testing::ReadFile("/proc/" + std::to_string(pid) + "/cmdline").find("fake_game.py") !=
         std::string::npos;
}

inline int RunningFakes(const std::string& state) {
  int running = 0;
  for (pid_t pid : StartedPrograms(state)) {
    running += FakeRuns(pid);
  }
  return running;
}

}  // namespace dca::process_testing
