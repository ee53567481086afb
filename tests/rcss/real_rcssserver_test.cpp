// Real games: the rcss runner with a real rcssserver (RCSSSERVER=path, else rcssserver on
// PATH) and two teams of fake_team kickers, short games (half_time 10). The score the runner
// reports must be the one rcssserver wrote into its game log, read here on its own from the
// "(result ...)" line. Without an rcssserver the test skips itself and says why.
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <regex>

#include <gtest/gtest.h>

#include "common/config.h"
#include "common/process/game_failure.h"
#include "common/random.h"
#include "tests/rcss/rcss_test_support.h"
#include "worker/runners/rcss_runner.h"

namespace dca::worker {
namespace {

namespace fs = std::filesystem;

std::string FindRcssserver() {
  if (const char* path = std::getenv("RCSSSERVER"); path != nullptr && *path != '\0') {
    return path;
  }
  const char* search = std::getenv("PATH");
  std::string dirs = search ? search : "/usr/local/bin:/usr/bin:/bin";
  size_t start = 0;
  while (start <= dirs.size()) {
    const size_t end = std::min(dirs.find(':', start), dirs.size());
    const fs::path candidate = fs::path(dirs.substr(start, end - start)) / "rcssserver";
    if (access(candidate.c_str(), X_OK) == 0) {
      return candidate.string();
    }
    start = end + 1;
  }
  return "";
}

TEST(RealRcssserverTest, PlaysShortGamesAndReadsTheScoreRcssserverLogged) {
  const std::string server = FindRcssserver();
  if (server.empty()) {
    GTEST_SKIP() << "no rcssserver: set RCSSSERVER=/path/to/rcssserver or put it on PATH";
  }
  testing::TempDir dir;
  const std::string tag = testing::UniqueTag();
  nlohmann::json doc = testing::FakeRcssConfig(dir.path(), tag);
  nlohmann::json& rcss = doc["rcss"];
  rcss["server"]["command"] = {server};
  rcss["server"]["parameters"] = {{"server::half_time", 10},
                                  {"server::nr_extra_halfs", 0},
                                  {"server::penalty_shoot_outs", false},
                                  {"server::kick_off_wait", 10},
                                  {"server::game_over_wait", 10},
                                  {"server::text_logging", false}};
  for (nlohmann::json* team : {&rcss["team"], &rcss["opponents"]["Opp"]}) {
    (*team)["command"].push_back("--mode");
    (*team)["command"].push_back("kicker");
  }
  rcss["isolation"] = "auto";
  rcss["timeouts"] = {{"start_s", 10}, {"connect_s", 20}, {"game_s", 120}, {"kill_grace_s", 2}};
  rcss["logs"] = {{"keep", "all"}, {"dir", dir.path() + "/logs"}, {"compress", false}};
  RcssRunner runner(MakeRcssGames(ParseConfig(doc, dir.path())));

  for (int game = 0; game < 2; ++game) {
    MatchJob job;
    job.test = 1;
    job.game_index = game;
    job.seed = GameSeed(7, 0, game);
    job.side = game == 0 ? Side::kLeft : Side::kRight;
    job.design = DesignPoint({11, 2, 3, 10, 9, 6, 4, 5, 7, 8});
    GameOutcome outcome;
    try {
      outcome = runner.Play(job);
    } catch (const GameFailure& failure) {
      FAIL() << "game " << game << ": " << failure.kind() << ": " << failure.what();
    }
    // rcssserver's own record: "(result <time> <Left>_<l>-vs-<Right>_<r>)" in the game log.
    const fs::path logs = fs::path(dir.path()) / "logs" / "rcss-test" / "test-1" /
                          ("Opp-game-" + std::to_string(game)) / "logs";
    std::smatch m;
    bool found = false;
    for (const auto& entry : fs::directory_iterator(logs)) {
      std::ifstream in(entry.path(), std::ios::binary);
      for (std::string line; std::getline(in, line);) {
        static const std::regex kResult(R"(\(result \d+ (\S+)_(\d+)-vs-(\S+)_(\d+)\))");
        if (std::regex_search(line, m, kResult)) {
          found = true;
          const int left = std::stoi(m[2].str());
          const int right = std::stoi(m[4].str());
          EXPECT_EQ(m[1].str(), game == 0 ? "Optimised" : "Opp");
          EXPECT_EQ(outcome.goals_for, game == 0 ? left : right) << line;
          EXPECT_EQ(outcome.goals_against, game == 0 ? right : left) << line;
        }
      }
    }
    EXPECT_TRUE(found) << "no (result ...) line in the game log under " << logs;
    std::cout << "game " << game << " (" << (game == 0 ? "left" : "right")
              << "): " << outcome.goals_for << "-" << outcome.goals_against << " in "
              << outcome.duration_s << " s\n";
  }
  EXPECT_TRUE(testing::ProcessesTagged(tag).empty());
}

}  // namespace
}  // namespace dca::worker
