#include "tests/rcss/rcss_test_support.h"

#include <unistd.h>

#include <atomic>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <random>
#include <stdexcept>
#include <thread>

#include <gtest/gtest.h>

namespace dca::testing {

namespace fs = std::filesystem;

std::string UniqueTag() {
  std::random_device entropy;
  return std::to_string(getpid()) + "-" + std::to_string(entropy());
}

nlohmann::json FakeRcssConfig(const std::string& dir, const std::string& tag) {
  const nlohmann::json env = {{"DCA_TEST_TAG", tag}};
  const nlohmann::json team = {FAKE_TEAM, "-h", "{host}", "-p", "{port}", "-t", "{team}"};
  return {{"run", {{"name", "rcss-test"}, {"seed", 7}}},
          {"design", {{"initial", {11, 2, 3, 10, 9, 6, 4, 5, 7, 8}}}},
          {"opponents", {{{"name", "Opp"}}}},
          {"evaluation", {{"kind", "rcss"}}},
          {"rcss",
           {{"server",
             {{"command", {FAKE_RCSSSERVER}},
              {"parameters",
               {{"server::half_time", 1},
                {"server::nr_extra_halfs", 0},
                {"server::penalty_shoot_outs", false},
                {"server::kick_off_wait", 10},
                {"server::game_over_wait", 10}}},
              {"env", env}}},
            {"team", {{"name", "Optimised"}, {"command", team}, {"env", env}}},
            {"opponents", {{"Opp", {{"command", team}, {"env", env}}}}},
            {"work_dir", dir + "/work"},
            {"lock_dir", dir + "/locks"},
            {"timeouts", {{"start_s", 5}, {"connect_s", 5}, {"game_s", 20}, {"kill_grace_s", 0.5}}},
            {"logs", {{"keep", "failed"}, {"dir", dir + "/logs"}}}}}};
}

std::vector<std::string> ProcessesTagged(const std::string& tag) {
  const std::string marker = "DCA_TEST_TAG=" + tag;
  std::vector<std::string> found;
  std::error_code error;
  for (const auto& entry : fs::directory_iterator("/proc", error)) {
    const std::string pid = entry.path().filename().string();
    if (pid.find_first_not_of("0123456789") != std::string::npos) {
      continue;
    }
    std::ifstream environ(entry.path() / "environ", std::ios::binary);
    bool tagged = false;
    for (std::string item; std::getline(environ, item, '\0');) {
      tagged = tagged || item == marker;
    }
    std::ifstream stat(entry.path() / "stat");
    std::string stat_line;
    std::getline(stat, stat_line);
    // A zombie has no environment left: it counts when its command is one of the fakes and
    // its parent is this test (the runner made it a subreaper of the games' orphans).
    const bool zombie_of_ours =
        stat_line.find(") Z ") != std::string::npos &&
        (stat_line.find("(fake_") != std::string::npos ||
         stat_line.find("(rcssserver") != std::string::npos) &&
        stat_line.find(") Z " + std::to_string(getpid()) + " ") != std::string::npos;
    if (tagged || zombie_of_ours) {
      found.push_back(stat_line.substr(0, stat_line.find(')') + 12));
    }
  }
  return found;
}

int FakeLeftGoals(uint64_t seed) {
  return static_cast<int>(seed % 4);
}

int FakeRightGoals(uint64_t seed) {
  return static_cast<int>((seed / 4) % 3);
}

}  // namespace dca::testing
