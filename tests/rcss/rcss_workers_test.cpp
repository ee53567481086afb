// Two dca-worker processes with 4 slots each on one machine play 40 fast fake games for one
// master: no two games ever share a port (no game fails, and no server ever found its ports
// taken), and no process of any game is left.
#include <signal.h>

#include <chrono>
#include <filesystem>
#include <iostream>
#include <map>
#include <memory>
#include <set>
#include <string>

#include <gtest/gtest.h>

#include "common/config.h"
#include "common/random.h"
#include "common/wire/messages.h"
#include "tests/rcss/rcss_test_support.h"
#include "tests/support/jobs.h"
#include "tests/support/process.h"
#include "tests/worker/fake_master.h"

namespace dca {
namespace {

using std::chrono::milliseconds;

TEST(RcssWorkersTest, TwoWorkersOfFourSlotsPlayFortyGamesWithoutAClash) {
  testing::TempDir dir;
  const std::string tag = testing::UniqueTag();
  nlohmann::json doc = testing::FakeRcssConfig(dir.path(), tag);
  // A narrow range, so that eight games at once really compete for the blocks.
  doc["rcss"]["ports"] = {{"first", 23000}, {"last", 23029}};
  const Config config = ParseConfig(doc, dir.path());
  const nlohmann::json runner = {
      {"kind", "rcss"}, {"cores_per_game", 1.5}, {"config", config.effective}};

  testing::FakeMaster master;
  std::vector<std::unique_ptr<testing::ChildProcess>> workers;
  for (int w = 0; w < 2; ++w) {
    workers.push_back(std::make_unique<testing::ChildProcess>(
        std::vector<std::string>{DCA_WORKER_BINARY, "--connect", master.endpoint(), "--slots", "4",
                                 "--name", "w" + std::to_string(w), "--log-level", "info"},
        dir.path() + "/worker" + std::to_string(w) + ".log"));
  }
  std::map<std::string, int> credit;  // routing id -> slots free
  constexpr int kGames = 40;
  int next = 0;
  std::map<int64_t, wire::Result> results;
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(120);
  const auto started = std::chrono::steady_clock::now();
  while (static_cast<int>(results.size()) < kGames && std::chrono::steady_clock::now() < deadline) {
    for (auto& worker : workers) {
      ASSERT_TRUE(worker->Running()) << "a worker exited:\n" << worker->Log();
    }
    const std::optional<testing::FromWorker> got = master.Receive(milliseconds(500));
    if (!got) {
      continue;
    }
    if (std::holds_alternative<wire::Hello>(got->message)) {
      master.KeepAlive(got->id);
      master.Send(got->id, wire::Welcome{wire::kProtocolVersion, "rcss-test", runner, 100, 50});
    } else if (const auto* ready = std::get_if<wire::Ready>(&got->message)) {
      credit[got->id] = ready->slots;
    } else if (const auto* result = std::get_if<wire::Result>(&got->message)) {
      results[result->job] = *result;
      ++credit[got->id];
      master.Send(got->id, wire::Ack{{result->job}});
    }
    for (auto& [id, slots] : credit) {
      while (slots > 0 && next < kGames) {
        master.Send(id,
                    testing::InitialDesignJob(config, next, next, "lease" + std::to_string(next)));
        --slots;
        ++next;
      }
    }
  }
  ASSERT_EQ(static_cast<int>(results.size()), kGames);
  EXPECT_EQ(credit.size(), 2U);  // both workers played
  std::cout << kGames << " games in "
            << std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count()
            << " s\n";
  for (const auto& [id, result] : results) {
    ASSERT_TRUE(result.outcome) << "job " << id << ": " << result.failure->kind << ": "
                                << result.failure->detail;
    const uint64_t seed = GameSeed(config.seed, 0, static_cast<int>(id));
    const bool left = id % 2 == 0;
    EXPECT_EQ(result.outcome->goals_for,
              left ? testing::FakeLeftGoals(seed) : testing::FakeRightGoals(seed));
  }
  for (auto& [id, slots] : credit) {
    master.Send(id, wire::Stop{"done"});
  }
  for (auto& worker : workers) {
    EXPECT_EQ(worker->Wait(milliseconds(10000)), 0);
    EXPECT_EQ(worker->Log().find("trying other ports"), std::string::npos) << worker->Log();
  }
  EXPECT_TRUE(testing::ProcessesTagged(tag).empty());
}

// What a user does with Ctrl-C in the middle of real games: the master stops, tells its local
// worker to stop, and the worker cancels its games; no server or team outlives the master.
TEST(RcssWorkersTest, AMasterStoppedMidGameLeavesNoGameBehind) {
  testing::TempDir dir;
  const std::string tag = testing::UniqueTag();
  nlohmann::json doc = testing::FakeRcssConfig(dir.path(), tag);
  // Servers stuck mid-match with a team that ignores SIGTERM: only a cancel ends them early.
  doc["rcss"]["server"]["env"]["FAKE_RCSS_FAULT"] = "hang";
  doc["rcss"]["opponents"]["Opp"]["command"].push_back("--fault");
  doc["rcss"]["opponents"]["Opp"]["command"].push_back("hang");
  doc["rcss"]["opponents"]["Opp"]["command"].push_back("--at");
  doc["rcss"]["opponents"]["Opp"]["command"].push_back("5");
  doc["rcss"]["timeouts"]["game_s"] = 120;
  testing::WriteFile(dir.File("config.json"), doc.dump());
  testing::ChildProcess master(
      {DCA_MASTER_BINARY, "run", "--config", dir.File("config.json"), "--db", dir.File("run.db"),
       "--local-workers", "1", "--worker-slots", "2", "--log-level", "info"},
      dir.File("master.log"));
  // Two games under way: two servers and their four teams.
  ASSERT_TRUE(testing::WaitFor([&] { return testing::ProcessesTagged(tag).size() >= 6; },
                               std::chrono::seconds(20)))
      << testing::ReadFile(dir.File("master.log"));
  const auto stopped = std::chrono::steady_clock::now();
  master.Signal(SIGINT);
  EXPECT_EQ(master.Wait(std::chrono::seconds(20)), 0) << master.Log();
  EXPECT_LT(std::chrono::steady_clock::now() - stopped, std::chrono::seconds(10));
  EXPECT_NE(master.Log().find("Resume with the same command"), std::string::npos) << master.Log();
  const std::vector<std::string> left = testing::ProcessesTagged(tag);
  EXPECT_TRUE(left.empty()) << left.size() << " processes outlived the master, e.g. "
                            << left.front();
}

// A batch evaluation plays real-game variants on the workers: each variant's own start
// command, the job's seed, sides alternating, the score read as for a search.
TEST(RcssWorkersTest, ABatchEvaluationPlaysEachVariantsOwnTeam) {
  testing::TempDir dir;
  const std::string tag = testing::UniqueTag();
  nlohmann::json doc = testing::FakeRcssConfig(dir.path(), tag);
  nlohmann::json variant_team = doc["rcss"]["team"];
  variant_team["name"] = "Variant";
  constexpr int kGames = 4;
  doc["rcss"]["logs"]["keep"] = "all";
  doc["evaluate"] = {
      {"games", kGames},
      {"variants", {{{"name", "base"}}, {{"name", "other"}, {"rcss", variant_team}}}}};
  testing::WriteFile(dir.File("config.json"), doc.dump());
  const testing::CommandResult run = testing::RunCommand(
      std::string(DCA_MASTER_BINARY) + " evaluate --config " + dir.File("config.json") + " --db " +
      dir.File("batch.db") + " --local-workers 1 --worker-slots 2 --format json");
  ASSERT_EQ(run.exit_code, 0) << run.out << run.err;
  const nlohmann::json rows = nlohmann::json::parse(run.out);
  ASSERT_EQ(rows.size(), 2U);
  // The fake server's score follows player::random_seed: the same games for both variants.
  double expected = 0;
  const Config config = ParseConfig(doc, dir.path());
  for (int g = 0; g < kGames; ++g) {
    const uint64_t seed = GameSeed(config.seed, 0, g);
    const int left = testing::FakeLeftGoals(seed), right = testing::FakeRightGoals(seed);
    expected += (g % 2 == 0 ? left - right : right - left) / static_cast<double>(kGames);
  }
  for (const nlohmann::json& row : rows) {
    EXPECT_EQ(row["fitness"]["games"], kGames) << row.dump();
    EXPECT_DOUBLE_EQ(row["fitness"]["goal_diff"].get<double>(), expected) << row.dump();
  }
  // Each variant's games were played by its own team: the game logs carry the team names.
  for (const auto& [test, team] : {std::pair{0, "Optimised"}, std::pair{1, "Variant"}}) {
    const std::filesystem::path kept = std::filesystem::path(dir.path()) / "logs" / "rcss-test" /
                                       ("test-" + std::to_string(test)) / "Opp-game-0" / "logs";
    std::string names;
    for (const auto& file : std::filesystem::directory_iterator(kept)) {
      names += file.path().filename().string() + " ";
    }
    EXPECT_NE(names.find(std::string("-") + team + "_"), std::string::npos) << names;
  }
  EXPECT_TRUE(testing::ProcessesTagged(tag).empty());
}

// A bad node cannot sink a run: three workers on one machine, one of them started with
// FAKE_RCSS_FAULT=exit_early in its environment, so its servers never start (as on a node
// without rcssserver). The run ends with exactly the table of a run without that worker, no job
// failed, and the bad worker is named as quarantined.
TEST(RcssWorkersTest, ABadNodeIsQuarantinedAndTheRunEndsWithTheTableOfTheGoodOnes) {
  testing::TempDir dir;
  const std::string tag = testing::UniqueTag();
  nlohmann::json doc = testing::FakeRcssConfig(dir.path(), tag);
  doc["evaluate"] = {{"games", 8},
                     {"variants", {{{"name", "base"}}, {{"name", "again"}}, {{"name", "third"}}}}};
  testing::WriteFile(dir.File("config.json"), doc.dump());
  const std::string master_binary = DCA_MASTER_BINARY;
  const testing::CommandResult reference = testing::RunCommand(
      master_binary + " evaluate --config " + dir.File("config.json") + " --db " +
      dir.File("reference.db") + " --local-workers 1 --worker-slots 2 --format json");
  ASSERT_EQ(reference.exit_code, 0) << reference.err;

  const std::string endpoint = "tcp://127.0.0.1:" + std::to_string(testing::FreeTcpPort());
  testing::ChildProcess master({DCA_MASTER_BINARY, "evaluate", "--config", dir.File("config.json"),
                                "--db", dir.File("run.db"), "--bind", endpoint, "--insecure",
                                "--local-workers", "0", "--format", "json"},
                               dir.File("master.log"));
  std::vector<std::unique_ptr<testing::ChildProcess>> workers;
  for (const std::string name : {"bad", "good1", "good2"}) {
    std::vector<std::string> args = {DCA_WORKER_BINARY, "--connect", endpoint, "--slots", "2",
                                     "--name",          name};
    if (name == "bad") {
      args.insert(args.begin(), {"/usr/bin/env", "FAKE_RCSS_FAULT=exit_early"});
    }
    workers.push_back(std::make_unique<testing::ChildProcess>(args, dir.File(name + ".log")));
  }
  EXPECT_EQ(master.Wait(std::chrono::seconds(180)), 0) << master.Log();
  const testing::CommandResult table =
      testing::RunCommand(master_binary + " table --db " + dir.File("run.db") + " --format json");
  EXPECT_EQ(table.out, reference.out) << "the table of a run without the bad worker";
  const testing::CommandResult status =
      testing::RunCommand(master_binary + " status --db " + dir.File("run.db") + " --format json");
  ASSERT_EQ(status.exit_code, 0) << status.err;
  const nlohmann::json s = nlohmann::json::parse(status.out);
  EXPECT_EQ(s["games"]["failed"], 0) << "no job was marked failed";
  ASSERT_EQ(s["quarantined"].size(), 1u) << status.out;
  EXPECT_EQ(s["quarantined"][0]["worker"], "bad");
  EXPECT_NE(master.Log().find("worker bad is quarantined"), std::string::npos) << master.Log();
  const testing::CommandResult text =
      testing::RunCommand(master_binary + " status --db " + dir.File("run.db"));
  EXPECT_NE(text.out.find("quarantined  bad since"), std::string::npos) << text.out;
  for (auto& worker : workers) {
    EXPECT_EQ(worker->Wait(std::chrono::seconds(20)), 0) << worker->Log();
  }
  EXPECT_TRUE(testing::ProcessesTagged(tag).empty());
  // The user fixes the node and releases it; a second release has nothing to do.
  const testing::CommandResult release =
      testing::RunCommand(master_binary + " release --db " + dir.File("run.db") + " --worker bad");
  EXPECT_EQ(release.exit_code, 0) << release.err;
  EXPECT_NE(release.out.find("released worker bad from quarantine"), std::string::npos)
      << release.out;
  EXPECT_EQ(testing::RunCommand(master_binary + " status --db " + dir.File("run.db"))
                .out.find("quarantined  bad"),
            std::string::npos);
  EXPECT_NE(
      testing::RunCommand(master_binary + " release --db " + dir.File("run.db") + " --worker bad")
          .out.find("is not in quarantine"),
      std::string::npos);
  const testing::CommandResult unknown = testing::RunCommand(
      master_binary + " release --db " + dir.File("run.db") + " --worker nobody");
  EXPECT_EQ(unknown.exit_code, 2);
  EXPECT_NE(unknown.err.find("--worker nobody: no such worker"), std::string::npos) << unknown.err;
}

}  // namespace
}  // namespace dca
