// `dca-master table` as dca-master runs it (AddBatchCommands), against fixture databases
// written through the store's public API: a batch evaluation and a tournament whose every game
// is chosen here, in every format, with the exact output. The tournament's games make a
// rock-paper-scissors cycle whose Nash weights are known in closed form: (3/7, 1/7, 3/7).
#include "master/cli/batch_commands.h"

#include <gtest/gtest.h>
#include <stdlib.h>

#include <filesystem>
#include <sstream>

#include <nlohmann/json.hpp>

#include "master/batch/plan.h"
#include "master/evaluation/sharding.h"
#include "master/run.h"
#include "master/store/run_store.h"
#include "tests/support/process.h"
#include "tests/support/subcommand.h"

namespace dca {
namespace {

using nlohmann::json;

using Result = testing::SubcommandResult;

Result Command(std::vector<std::string> args) {
  const std::atomic<bool> stop{false};
  return testing::RunSubcommand(std::move(args), [&](CLI::App& app, std::function<int()>& action,
                                                     std::ostream* out, std::ostream* err) {
    AddBatchCommands(app, action, {&stop, nullptr, [] {}, "dca-master", out, err});
  });
}

Config FixtureConfig(bool strengths) {
  json opponents = json::array();
  const std::vector<std::pair<std::string, double>> teams = {
      {"HELIOS2018", 2.0}, {"MT2018", 1.0}, {"Gliders2013", 0.5}};
  double strength = 0.3;
  for (const auto& [name, weight] : teams) {
    json surrogate = {{"goals_for", {0.0, 2.0}}, {"goals_against", {4.0, 0.0}}};
    if (strengths) {
      surrogate["strength"] = strength;
      strength += 0.2;
    }
    opponents.push_back({{"name", name}, {"weight", weight}, {"surrogate", surrogate}});
  }
  json document = {
      {"run", {{"name", "fixture"}, {"seed", 7}}},
      {"design", {{"elements", {2, 3, 4}}, {"initial", {4, 2, 3}}}},
      {"opponents", opponents},
      {"evaluation", {{"kind", "surrogate"}}},
      {"surrogate", {{"role_weights", {{"2", 1.0}, {"3", 0.5}, {"4", 0.25}}}}},
      {"evaluate",
       {{"games", 3},
        {"variants",
         {{{"name", "v1.6"}, {"design", {2, 3, 4}}}, {{"name", "v2.6"}, {"design", {4, 3, 2}}}}}}},
      {"tournament", {{"games", 2}}}};
  if (!strengths) {
    document.erase("tournament");  // a tournament needs the strengths
  }
  return ParseConfig(document, ".");
}

// The expected output is tests/batch/fixtures/<name>.txt. With DCA_UPDATE_FIXTURES set, the
// output is written there instead (then check the diff by hand before committing it).
void ExpectFixture(const std::string& out, const std::string& name) {
  const std::string file = std::string(DCA_SOURCE_DIR) + "/tests/batch/fixtures/" + name + ".txt";
  if (getenv("DCA_UPDATE_FIXTURES") != nullptr) {
    testing::WriteFile(file, out);
  }
  EXPECT_EQ(out, testing::ReadFile(file)) << "fixture " << file;
}

void Done(RunStore& store, int64_t job, int goals_for, int goals_against) {
  JobWrites writes;
  writes.leased.push_back({job, 1, "w1", "", "", "lease", false});
  writes.ended.push_back({job, 1, "w1", "ok", "", "", false});
  writes.done.push_back({job, 1, "w1", {goals_for, goals_against, 600.0}});
  store.Commit(writes);
}

class BatchCommandsTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new testing::TempDir();
    {
      // Variant v plays opponent o in game g with goals (v + 2g + o) % 4 against (o + g) % 3;
      // v2.6 has only two of its three games against Gliders2013 so far.
      const Config plan = EvaluatePlan(FixtureConfig(false), {});
      RunStore store = RunStore::Open(Evaluation(), RunStore::Mode::kReadWrite);
      CheckSameRun(plan, store, "evaluate");
      for (int v = 0; v < 2; ++v) {
        const std::vector<JobRecord> jobs = store.EnsureJobs(
            ShardTest(plan, {v, plan.evaluate->variants[v].design, plan.evaluate->games, 0}));
        for (const JobRecord& job : jobs) {
          const int g = job.match.game_index, o = job.match.opponent;
          if (v == 1 && o == 2 && g == 2) {
            continue;
          }
          Done(store, job.id, (v + 2 * g + o) % 4, (o + g) % 3);
        }
      }
    }
    {
      // A beats B twice, B beats C twice, C beats A once and draws once.
      const Config plan = TournamentPlan(FixtureConfig(true), std::nullopt);
      RunStore store = RunStore::Open(Tournament(), RunStore::Mode::kReadWrite);
      CheckSameRun(plan, store, "tournament");
      const std::map<std::pair<int, int>, std::vector<std::pair<int, int>>> games = {
          {{0, 1}, {{2, 0}, {1, 0}}}, {{1, 2}, {{3, 1}, {1, 0}}}, {{0, 2}, {{1, 2}, {0, 0}}}};
      for (const JobRecord& job : store.EnsureJobs(ShardTournament(plan))) {
        const auto& [gf, ga] =
            games.at({static_cast<int>(job.match.test), job.match.opponent})[job.match.game_index];
        Done(store, job.id, gf, ga);
      }
    }
  }
  static void TearDownTestSuite() { delete dir_; }
  static std::string Evaluation() { return dir_->File("evaluate.db"); }
  static std::string Tournament() { return dir_->File("tournament.db"); }
  static testing::TempDir* dir_;
};

testing::TempDir* BatchCommandsTest::dir_ = nullptr;

TEST_F(BatchCommandsTest, EvaluationTable) {
  const Result r = Command({"table", "--db", Evaluation()});
  ASSERT_EQ(r.code, 0) << r.err;
  ExpectFixture(r.out, "evaluate.table");
}

TEST_F(BatchCommandsTest, EvaluationCsv) {
  const Result r = Command({"table", "--db", Evaluation(), "--format", "csv"});
  ASSERT_EQ(r.code, 0) << r.err;
  ExpectFixture(r.out, "evaluate.csv");
}

TEST_F(BatchCommandsTest, EvaluationJson) {
  const Result r = Command({"table", "--db", Evaluation(), "--format", "json"});
  ASSERT_EQ(r.code, 0) << r.err;
  ExpectFixture(r.out, "evaluate.json");
}

TEST_F(BatchCommandsTest, EvaluationMarkdownIsThePapersTableOne) {
  const Result r = Command({"table", "--db", Evaluation(), "--format", "markdown"});
  ASSERT_EQ(r.code, 0) << r.err;
  ExpectFixture(r.out, "evaluate.md");
}

TEST_F(BatchCommandsTest, TournamentTable) {
  const Result r = Command({"table", "--db", Tournament()});
  ASSERT_EQ(r.code, 0) << r.err;
  ExpectFixture(r.out, "tournament.table");
}

TEST_F(BatchCommandsTest, TournamentCsv) {
  const Result r = Command({"table", "--db", Tournament(), "--format", "csv"});
  ASSERT_EQ(r.code, 0) << r.err;
  ExpectFixture(r.out, "tournament.csv");
}

TEST_F(BatchCommandsTest, TournamentJson) {
  const Result r = Command({"table", "--db", Tournament(), "--format", "json"});
  ASSERT_EQ(r.code, 0) << r.err;
  ExpectFixture(r.out, "tournament.json");
}

TEST_F(BatchCommandsTest, TournamentMarkdown) {
  const Result r = Command({"table", "--db", Tournament(), "--format", "markdown"});
  ASSERT_EQ(r.code, 0) << r.err;
  ExpectFixture(r.out, "tournament.md");
}

TEST_F(BatchCommandsTest, TournamentNashWeightsAreThoseOfTheCycle) {
  const Result r = Command({"table", "--db", Tournament(), "--format", "json"});
  ASSERT_EQ(r.code, 0) << r.err;
  const json t = json::parse(r.out);
  // Payoff A-B +1.5, B-C +1.5, C-A +0.5: p^T A = 0 gives p = (3/7, 1/7, 3/7).
  EXPECT_NEAR(t["records"][0]["nash_weight"].get<double>(), 3.0 / 7.0, 1e-6);
  EXPECT_NEAR(t["records"][1]["nash_weight"].get<double>(), 1.0 / 7.0, 1e-6);
  EXPECT_NEAR(t["records"][2]["nash_weight"].get<double>(), 3.0 / 7.0, 1e-6);
  // Points 7, 6 and 4 of 17.
  EXPECT_EQ(t["records"][0]["points"], 7);
  EXPECT_EQ(t["records"][1]["points"], 6);
  EXPECT_EQ(t["records"][2]["points"], 4);
  EXPECT_DOUBLE_EQ(t["records"][2]["points_weight"].get<double>(), 4.0 / 17.0);
}

TEST_F(BatchCommandsTest, ArgumentErrors) {
  Result r = Command({"table", "--db", Evaluation(), "--format", "dot"});
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("--format"), std::string::npos) << r.err;
  r = Command({"table", "--db", dir_->File("missing.db")});
  EXPECT_EQ(r.code, 1);
  EXPECT_FALSE(std::filesystem::exists(dir_->File("missing.db")));
  r = Command({"table"});
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("--db"), std::string::npos) << r.err;
}

}  // namespace
}  // namespace dca
