// RcssRunner against fake_rcssserver and fake_team: valid games from either side, every
// failure class with its detail, retries, the log policy, and after every game an empty
// process table (every command carries DCA_TEST_TAG, which the check looks for).
#include <chrono>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <thread>

#include <gtest/gtest.h>

#include "common/config.h"
#include "common/process/game_failure.h"
#include "common/random.h"
#include "tests/rcss/rcss_test_support.h"
#include "worker/runners/game_namespace.h"
#include "worker/runners/rcss_runner.h"

namespace dca::worker {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;
using testing::FakeLeftGoals;
using testing::FakeRightGoals;
using testing::ProcessesTagged;
using testing::TempDir;

std::string ReadText(const fs::path& file) {
  std::ifstream in(file);
  return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
}

class RcssRunnerTest : public ::testing::Test {
 protected:
  void SetUp() override {
    tag_ = testing::UniqueTag();
    doc_ = testing::FakeRcssConfig(dir_.path(), tag_);
  }

  void TearDown() override {
    const std::vector<std::string> left = ProcessesTagged(tag_);
    EXPECT_TRUE(left.empty()) << left.size() << " processes of the game survived it, e.g. "
                              << left.front();
  }

  json& rcss() { return doc_["rcss"]; }
  void OpponentArgs(const std::vector<std::string>& extra) {
    for (const std::string& arg : extra) {
      rcss()["opponents"]["Opp"]["command"].push_back(arg);
    }
  }
  void ServerEnv(const std::string& name, const std::string& value) {
    rcss()["server"]["env"][name] = value;
  }

  static MatchJob Job(int game, Side side = Side::kLeft) {
    MatchJob job;
    job.test = 3;
    job.opponent = 0;
    job.game_index = game;
    job.seed = GameSeed(7, 0, game);
    job.side = side;
    job.design = DesignPoint({11, 2, 3, 10, 9, 6, 4, 5, 7, 8});
    return job;
  }

  std::unique_ptr<RcssRunner> Runner() {
    return std::make_unique<RcssRunner>(MakeRcssGames(ParseConfig(doc_, dir_.path())));
  }

  // The failure's kind; its detail goes to detail_.
  std::string FailureOf(const MatchJob& job) {
    try {
      const GameOutcome outcome = Runner()->Play(job);
      ADD_FAILURE() << "the game was valid: " << outcome.goals_for << "-" << outcome.goals_against;
      return "";
    } catch (const GameFailure& failure) {
      detail_ = failure.what();
      return failure.kind();
    }
  }

  fs::path Kept(int game) const {
    return fs::path(dir_.path()) / "logs" / "rcss-test" / "test-3" /
           ("Opp-game-" + std::to_string(game));
  }

  TempDir dir_;
  std::string tag_;
  json doc_;
  std::string detail_;
};

TEST_F(RcssRunnerTest, PlaysValidGamesAndCountsGoalsFromTheOptimisedTeamsSide) {
  const std::unique_ptr<RcssRunner> runner = Runner();
  for (int game = 0; game < 4; ++game) {
    const MatchJob job = Job(game, game % 2 == 0 ? Side::kLeft : Side::kRight);
    const GameOutcome outcome = runner->Play(job);
    const int left = FakeLeftGoals(job.seed);
    const int right = FakeRightGoals(job.seed);
    EXPECT_EQ(outcome.goals_for, job.side == Side::kLeft ? left : right) << game;
    EXPECT_EQ(outcome.goals_against, job.side == Side::kLeft ? right : left) << game;
    EXPECT_GT(outcome.duration_s, 0.0);
    EXPECT_LT(outcome.duration_s, 5.0);
  }
  EXPECT_FALSE(fs::exists(Kept(0)));                          // logs.keep "failed"
  EXPECT_TRUE(fs::is_empty(fs::path(dir_.path()) / "work"));  // game directories removed
}

TEST_F(RcssRunnerTest, HandsTheDesignToTheOptimisedTeamOnly) {
  rcss()["logs"] = {{"keep", "all"}, {"dir", dir_.path() + "/logs"}, {"compress", false}};
  rcss()["team"]["cwd"] = "{match_dir}/team";
  rcss()["opponents"]["Opp"]["cwd"] = "{match_dir}/opponent";
  const MatchJob job = Job(5, Side::kRight);
  Runner()->Play(job);
  const std::string team = ReadText(Kept(5) / "team" / "dca_env.txt");
  EXPECT_NE(team.find("DCA_DESIGN=11 2 3 10 9 6 4 5 7 8\n"), std::string::npos) << team;
  EXPECT_NE(team.find("DCA_SIDE=right\n"), std::string::npos) << team;
  EXPECT_NE(team.find("DCA_SEED=" + std::to_string(job.seed) + "\n"), std::string::npos) << team;
  EXPECT_NE(team.find("/design.json\n"), std::string::npos) << team;
  const std::string opponent = ReadText(Kept(5) / "opponent" / "dca_env.txt");
  EXPECT_NE(opponent.find("DCA_DESIGN=\n"), std::string::npos) << opponent;
  EXPECT_NE(opponent.find("DCA_SIDE=left\n"), std::string::npos) << opponent;
  const json design = json::parse(ReadText(Kept(5) / "design.json"));
  EXPECT_EQ(design["design"], json({11, 2, 3, 10, 9, 6, 4, 5, 7, 8}));
  EXPECT_EQ(design["side"], "right");
  // The server got the forced parameters, the seed among them.
  const std::string command = ReadText(Kept(5) / "server.command");
  EXPECT_NE(command.find("player::random_seed=" + std::to_string(job.seed)), std::string::npos);
  EXPECT_NE(command.find("server::synch_mode=true"), std::string::npos);
  const json result = json::parse(ReadText(Kept(5) / "result.json"));
  EXPECT_TRUE(result.contains("outcome"));
}

TEST_F(RcssRunnerTest, AnUnknownServerParameterIsBadServerParameter) {
  rcss()["server"]["parameters"]["server::no_such_parameter"] = 1;
  EXPECT_EQ(FailureOf(Job(0)), failure::kBadServerParameter);
  EXPECT_NE(detail_.find("has no parameter called 'no_such_parameter'"), std::string::npos)
      << detail_;
}

TEST_F(RcssRunnerTest, AServerThatCannotStartIsServerFailedToStart) {
  rcss()["server"]["command"] = {dir_.path() + "/no-such-rcssserver"};
  EXPECT_EQ(FailureOf(Job(0)), failure::kServerFailedToStart);
  EXPECT_NE(detail_.find("no-such-rcssserver"), std::string::npos) << detail_;

  rcss()["server"]["command"] = {FAKE_RCSSSERVER};
  ServerEnv("FAKE_RCSS_FAULT", "exit_early");
  EXPECT_EQ(FailureOf(Job(0)), failure::kServerFailedToStart);
  EXPECT_NE(detail_.find("exited with code 1 before binding"), std::string::npos) << detail_;

  ServerEnv("FAKE_RCSS_FAULT", "no_bind");
  rcss()["timeouts"]["start_s"] = 0.3;
  EXPECT_EQ(FailureOf(Job(0)), failure::kServerFailedToStart);
  EXPECT_NE(detail_.find("did not bind"), std::string::npos) << detail_;
}

TEST_F(RcssRunnerTest, TeamsThatDoNotAllConnectAreTeamNotConnected) {
  rcss()["timeouts"]["connect_s"] = 0.5;
  OpponentArgs({"--fault", "never_connect"});
  EXPECT_EQ(FailureOf(Job(0)), failure::kTeamNotConnected);
  EXPECT_NE(detail_.find("right team 'Opp' (the opponent) connected 0 of 11"), std::string::npos)
      << detail_;

  rcss()["opponents"]["Opp"]["command"].back() = "some";  // 7 players
  EXPECT_EQ(FailureOf(Job(0, Side::kRight)), failure::kTeamNotConnected);
  EXPECT_NE(detail_.find("left team 'Opp' (the opponent) connected 7 of 11"), std::string::npos)
      << detail_;

  rcss()["opponents"]["Opp"]["command"].back() = "wrong_name";
  EXPECT_EQ(FailureOf(Job(0)), failure::kTeamNotConnected);
  EXPECT_NE(detail_.find("'OppX'"), std::string::npos) << detail_;

  rcss()["opponents"]["Opp"]["command"] = {dir_.path() + "/no-such-team"};
  EXPECT_EQ(FailureOf(Job(0)), failure::kTeamNotConnected);
  EXPECT_NE(detail_.find("cannot start the right team 'Opp'"), std::string::npos) << detail_;
}

TEST_F(RcssRunnerTest, APlayerLostMidGameIsPlayerDisconnected) {
  OpponentArgs({"--fault", "crash", "--at", "5"});
  EXPECT_EQ(FailureOf(Job(0)), failure::kPlayerDisconnected);
  EXPECT_NE(detail_.find("player Opp "), std::string::npos) << detail_;
}

TEST_F(RcssRunnerTest, ACancelledGameEndsAtOnceAndLeavesNothing) {
  // A server stuck mid-match (and a team that ignores SIGTERM) would hold the slot for game_s.
  ServerEnv("FAKE_RCSS_FAULT", "hang");
  OpponentArgs({"--fault", "hang", "--at", "5"});
  rcss()["timeouts"]["game_s"] = 60;
  const std::unique_ptr<RcssRunner> runner = Runner();
  std::string kind;
  std::thread slot([&] {
    try {
      runner->Play(Job(0));
    } catch (const GameFailure& failure) {
      kind = failure.kind();
    }
  });
  // Cancel once the game is under way: the server and both teams are up.
  EXPECT_TRUE(testing::WaitFor([&] { return ProcessesTagged(tag_).size() >= 3; },
                               std::chrono::seconds(10)));
  const auto cancelled = std::chrono::steady_clock::now();
  runner->Cancel();
  slot.join();
  EXPECT_EQ(kind, failure::kAbandoned);
  EXPECT_LT(std::chrono::steady_clock::now() - cancelled, std::chrono::seconds(5));
  EXPECT_FALSE(fs::exists(Kept(0)));  // a cancelled game is no failure to look at
  // And every later game is refused before it starts anything.
  EXPECT_THROW(runner->Play(Job(1)), GameFailure);
}

TEST_F(RcssRunnerTest, AHangingTeamIsATimeoutAndIsKilled) {
  // The hanging team ignores SIGTERM: only SIGKILL ends it (TearDown checks).
  OpponentArgs({"--fault", "hang", "--at", "5"});
  rcss()["timeouts"]["game_s"] = 1.0;
  EXPECT_EQ(FailureOf(Job(0)), failure::kTimeout);
  EXPECT_NE(detail_.find("did not end within"), std::string::npos) << detail_;

  // With a server that gives up on silent clients first, as rcssserver does after 20 cycles.
  ServerEnv("FAKE_RCSS_MAX_WAIT_MS", "5");
  rcss()["server"]["parameters"]["server::half_time"] = 5;  // more than 20 cycles left to miss
  rcss()["timeouts"]["game_s"] = 20;
  EXPECT_EQ(FailureOf(Job(0)), failure::kTimeout);
  EXPECT_NE(detail_.find("gave up waiting"), std::string::npos) << detail_;
}

TEST_F(RcssRunnerTest, AServerThatDiesIsServerCrashed) {
  ServerEnv("FAKE_RCSS_FAULT", "crash");
  EXPECT_EQ(FailureOf(Job(0)), failure::kServerCrashed);
  EXPECT_NE(detail_.find("killed by signal 6"), std::string::npos) << detail_;
}

TEST_F(RcssRunnerTest, AResultThatDoesNotAddUpIsUnparseable) {
  ServerEnv("FAKE_RCSS_FAULT", "bad_score");
  EXPECT_EQ(FailureOf(Job(0)), failure::kUnparseable);
  EXPECT_NE(detail_.find("disagrees with the printed score"), std::string::npos) << detail_;
  ServerEnv("FAKE_RCSS_FAULT", "no_score");
  EXPECT_EQ(FailureOf(Job(0)), failure::kUnparseable);
  EXPECT_NE(detail_.find("without a score line"), std::string::npos) << detail_;
}

TEST_F(RcssRunnerTest, FailedGamesAreRetriedAsTheMasterDoes) {
  // The server crashes once (the marker says it did); attempts go on up to max_attempts.
  ServerEnv("FAKE_RCSS_FAULT", "crash");
  ServerEnv("FAKE_RCSS_MARKER", dir_.path() + "/crashed-once");
  const std::unique_ptr<RcssRunner> runner = Runner();
  const MatchJob job = Job(2);
  std::vector<std::string> failures;
  std::optional<GameOutcome> outcome;
  for (int attempt = 1; attempt <= 3 && !outcome; ++attempt) {
    try {
      outcome = runner->Play(job);
    } catch (const GameFailure& failure) {
      failures.push_back(failure.kind());
    }
  }
  EXPECT_EQ(failures, std::vector<std::string>{failure::kServerCrashed});
  ASSERT_TRUE(outcome);
  EXPECT_EQ(outcome->goals_for, FakeLeftGoals(job.seed));
  EXPECT_TRUE(fs::exists(Kept(2) / "result.json.gz"));  // the failed attempt's logs
}

TEST_F(RcssRunnerTest, PortsTakenBeforeTheServerBindsAreRetriedWithinTheGame) {
  ServerEnv("FAKE_RCSS_FAULT", "ports_in_use");
  ServerEnv("FAKE_RCSS_MARKER", dir_.path() + "/in-use-once");
  const MatchJob job = Job(1);
  const GameOutcome outcome = Runner()->Play(job);
  EXPECT_EQ(outcome.goals_against, FakeRightGoals(job.seed));
}

TEST_F(RcssRunnerTest, KeepsLogsAsThePolicySays) {
  rcss()["logs"]["keep"] = "all";
  Runner()->Play(Job(0));
  ASSERT_TRUE(fs::exists(Kept(0)));
  bool game_log = false;
  for (const auto& entry : fs::directory_iterator(Kept(0) / "logs")) {
    const std::string name = entry.path().filename().string();
    game_log |= name.find("-Optimised_") != std::string::npos && name.ends_with(".rcg.gz");
  }
  EXPECT_TRUE(game_log);
  EXPECT_TRUE(fs::exists(Kept(0) / "server.out.gz"));
  EXPECT_FALSE(fs::exists(Kept(0) / "conf"));

  rcss()["logs"]["keep"] = "none";
  ServerEnv("FAKE_RCSS_FAULT", "crash");
  EXPECT_EQ(FailureOf(Job(1)), failure::kServerCrashed);
  EXPECT_FALSE(fs::exists(Kept(1)));
}

TEST_F(RcssRunnerTest, ATeamThatDetachesFromItsGroupIsStillEnded) {
  OpponentArgs({"--detach"});
  const MatchJob job = Job(0);
  EXPECT_EQ(Runner()->Play(job).goals_for, FakeLeftGoals(job.seed));
}

TEST_F(RcssRunnerTest, GamesInNamespacesUseTheSamePortsWithoutMeeting) {
  try {
    GameNamespace::Create();
  } catch (const std::exception& e) {
    GTEST_SKIP() << "no namespaces here: " << e.what();
  }
  rcss()["isolation"] = "namespaces";
  const auto games = MakeRcssGames(ParseConfig(doc_, dir_.path()));
  std::vector<std::optional<GameOutcome>> outcomes(3);
  std::vector<std::thread> threads;
  for (int i = 0; i < 3; ++i) {
    threads.emplace_back([&, i] {
      RcssRunner runner(games);
      try {
        outcomes[static_cast<size_t>(i)] = runner.Play(Job(i));
      } catch (const std::exception& e) {
        ADD_FAILURE() << "game " << i << ": " << e.what();
      }
    });
  }
  for (std::thread& t : threads) {
    t.join();
  }
  for (int i = 0; i < 3; ++i) {
    ASSERT_TRUE(outcomes[static_cast<size_t>(i)]) << i;
    EXPECT_EQ(outcomes[static_cast<size_t>(i)]->goals_for, FakeLeftGoals(Job(i).seed));
  }
}

TEST_F(RcssRunnerTest, AJobOfAnotherRunIsARunnerError) {
  MatchJob job = Job(0);
  job.opponent = 4;
  EXPECT_THROW(Runner()->Play(job), std::invalid_argument);
  job = Job(0);
  job.design = DesignPoint({2, 3});
  EXPECT_THROW(Runner()->Play(job), std::invalid_argument);
}

}  // namespace
}  // namespace dca::worker
