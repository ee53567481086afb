// Dynamic Nash weights on real workers: a budgeted sequential search whose opponents' weights
// follow its best re-scores its stored tests exactly from their stored games, keeps the
// weights' history, resumes after kill -9 to the in-process run of the same seed, and a config
// naming a tournament it cannot use is refused before anything is written.
#include <signal.h>

#include <fstream>
#include <map>
#include <numeric>
#include <string>
#include <utility>
#include <vector>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "common/statistics.h"
#include "master/query/model.h"
#include "master/store/run_store.h"
#include "tests/integration/run_checks.h"
#include "tests/support/process.h"

namespace dca {
namespace {

using namespace std::chrono_literals;
using testing::ChildProcess;
using testing::CommandResult;
using testing::ReadFile;
using testing::RunCommand;
using testing::TempDir;
using testing::WaitFor;

// A round robin of rock-paper-scissors among A, B and C, as `table --format json` writes it.
nlohmann::json CycleTournament(const std::vector<std::string>& teams, bool complete) {
  return {{"complete", complete},
          {"teams", teams},
          {"payoff", {{nullptr, 1.0, -1.0}, {-1.0, nullptr, 1.0}, {1.0, -1.0, nullptr}}},
          {"games", {{0, 400, 400}, {400, 0, 400}, {400, 400, 0}}}};
}

// The small sequential search with a budget, against three opponents the team beats or loses to
// depending on its design, weighed by dynamic Nash weights from `tournament`.
std::string WriteDynamicConfig(const TempDir& dir, const std::string& tournament) {
  const std::string path = integration::WriteSmallSequentialConfig(dir, 0.002);
  std::ifstream in(path);
  nlohmann::json config = nlohmann::json::parse(in);
  config["opponents"] = {
      {{"name", "A"}, {"surrogate", {{"goals_for", {0.0, 1.5}}, {"goals_against", {3.0, 0.5}}}}},
      {{"name", "B"}, {"surrogate", {{"goals_for", {0.0, 2.0}}, {"goals_against", {5.0, 0.3}}}}},
      {{"name", "C"}, {"surrogate", {{"goals_for", {0.2, 3.0}}, {"goals_against", {3.0, 0.1}}}}}};
  config["search"]["budget"] = {{"games", 8000}};
  config["fitness"] = {{"weights", "dynamic-nash"}, {"tournament", tournament}};
  testing::WriteFile(path, config.dump(2));
  return path;
}

// Each stored test's fitness recomputed from its own stored games (the first games/3 of each
// opponent) with `weights`, and compared with the stored one.
void ExpectTestsScoredFromTheirGames(const std::string& db, const std::vector<double>& weights) {
  const RunStore store = RunStore::Open(db, RunStore::Mode::kReadOnly);
  const std::vector<TestRecord> tests = store.LoadTests();
  std::map<std::pair<int64_t, int>, std::map<int, GameOutcome>> games;  // (test, opponent)
  JobFilter done;
  done.state = "done";
  store.ForEachJob(done, [&](const JobRecord& job) {
    games[{job.match.test, job.match.opponent}][job.match.game_index] = *job.outcome;
  });
  ASSERT_FALSE(tests.empty());
  for (const TestRecord& test : tests) {
    std::vector<OpponentResult> results(weights.size());
    for (int o = 0; o < static_cast<int>(weights.size()); ++o) {
      for (const auto& [game, outcome] : games[{test.index, o}]) {
        if (game < test.fitness.games / static_cast<int64_t>(weights.size())) {
          results[o].AddGame(outcome.goals_for, outcome.goals_against);
        }
      }
    }
    const Fitness recomputed = PoolFitness(results, weights);
    EXPECT_EQ(recomputed.games, test.fitness.games) << "test " << test.index;
    // Welford's running sums merged stage by stage against one pass: equal but for rounding.
    EXPECT_NEAR(recomputed.goal_diff, test.fitness.goal_diff, 1e-12) << "test " << test.index;
    EXPECT_NEAR(recomputed.std_error, test.fitness.std_error, 1e-12) << "test " << test.index;
    EXPECT_NEAR(recomputed.points, test.fitness.points, 1e-12) << "test " << test.index;
  }
}

TEST(DynamicWeights, WorkersReScoreTheStoredTestsAndAKillMinus9ResumesTheSameRun) {
  TempDir dir;
  const std::string tournament = dir.File("round-robin.json");
  testing::WriteFile(tournament, CycleTournament({"A", "B", "C"}, true).dump());
  const std::string config = WriteDynamicConfig(dir, tournament);
  const std::string reference = integration::ReferenceCsv(dir, config);
  ASSERT_NE(reference.find(",weights\n"), std::string::npos) << reference;

  const std::string db = dir.File("run.db");
  const int kills =
      integration::KillMasterAt(dir, config, db, {"weights 2 from test", "test  20 phase 1"});
  EXPECT_GE(kills, 1) << "the run was too short to be killed";
  const CommandResult last = RunCommand(integration::kMaster + " run --config " + config +
                                        " --db " + db + " --local-workers 1");
  ASSERT_EQ(last.exit_code, 0) << last.err;
  EXPECT_EQ(integration::TestsCsv(db), reference);
  integration::ExpectEveryTestHasExactlyItsGames(db);
  EXPECT_LE(integration::CountOwnGamesDone(db), 8000);

  // The history: the round robin's weights, then those of each new best's row.
  const nlohmann::json status = integration::StatusJson(db);
  const nlohmann::json& history = status["weights"];
  ASSERT_GE(history.size(), 3u) << "the weights moved with the best: " << status.dump();
  EXPECT_TRUE(history[0]["best"].is_null());
  for (size_t i = 0; i < history.size(); ++i) {
    EXPECT_EQ(history[i]["number"].get<size_t>(), i);
    EXPECT_NEAR(history[i]["weights"][0].get<double>() + history[i]["weights"][1].get<double>() +
                    history[i]["weights"][2].get<double>(),
                1.0, 1e-9);
  }
  ExpectTestsScoredFromTheirGames(db, history.back()["weights"].get<std::vector<double>>());
  // `model` fits the stored games under the latest weights, as the tests' fitness is.
  const RunModel model = ReadRunModel(RunStore::Open(db, RunStore::Mode::kReadOnly), false);
  ASSERT_EQ(model.games.size(), model.tests.size());
  for (size_t t = 0; t < model.tests.size(); ++t) {
    const std::vector<double>& scores = model.games[t].scores;
    ASSERT_EQ(static_cast<int64_t>(scores.size()) * 3, model.tests[t].fitness.games) << t;
    EXPECT_NEAR(
        std::accumulate(scores.begin(), scores.end(), 0.0) / static_cast<double>(scores.size()),
        model.tests[t].fitness.goal_diff, 1e-9)
        << "test " << t;
  }

  const CommandResult tests = RunCommand(integration::kMaster + " tests --db " + db);
  EXPECT_NE(tests.out.find("weights 0  the round robin alone: A 0.3333, B 0.3333, C 0.3333"),
            std::string::npos)
      << tests.out;
  EXPECT_NE(tests.out.find("every goal_diff under weights " + std::to_string(history.size() - 1) +
                           ", the latest"),
            std::string::npos)
      << tests.out;
  const CommandResult text = RunCommand(integration::kMaster + " status --db " + db);
  EXPECT_NE(text.out.find("weights   phase 1: weights 0-"), std::string::npos) << text.out;
}

// Each bad tournament: exit 2, a message naming fitness.tournament and what is wrong, and no
// database written.
TEST(DynamicWeights, ATournamentThatCannotWeighTheOpponentsIsRefused) {
  TempDir dir;
  const std::string other = dir.File("other.json");
  testing::WriteFile(other, CycleTournament({"A", "B", "D"}, true).dump());
  const std::string unfinished = dir.File("unfinished.json");
  testing::WriteFile(unfinished, CycleTournament({"A", "B", "C"}, false).dump());
  const std::string garbage = dir.File("garbage.json");
  testing::WriteFile(garbage, "not a round robin");
  // A run database that holds a search, not a tournament.
  const std::string search_db = dir.File("search.db");
  ASSERT_EQ(RunCommand(integration::kMaster + " run --in-process --config " +
                       integration::WriteSmallConfig(dir, 0.0) + " --db " + search_db)
                .exit_code,
            0);
  const std::vector<std::pair<std::string, std::string>> cases = {
      {dir.File("missing.db"), "does not exist"},
      {other, "is a round robin of A, B, D, not of the opponents A, B, C"},
      {unfinished, "the round robin is not finished"},
      {garbage, "is not a round robin"},
      {search_db, "holds no tournament"}};
  for (const auto& [tournament, why] : cases) {
    TempDir run_dir;
    const std::string config = WriteDynamicConfig(run_dir, tournament);
    const std::string db = run_dir.File("run.db");
    const CommandResult run =
        RunCommand(integration::kMaster + " run --in-process --config " + config + " --db " + db);
    EXPECT_EQ(run.exit_code, 2) << tournament << ": " << run.err;
    EXPECT_NE(run.err.find("fitness.tournament: "), std::string::npos) << run.err;
    EXPECT_NE(run.err.find(why), std::string::npos) << run.err;
    EXPECT_FALSE(std::filesystem::exists(db)) << "nothing is written for " << tournament;
  }
}

// The round robin as `dca-master tournament` stores it: a finished one weighs the run, one
// stopped half-way is refused as not finished.
TEST(DynamicWeights, ATournamentDatabaseWeighsTheRunOnceItIsFinished) {
  TempDir dir;
  const std::string run_config = WriteDynamicConfig(dir, dir.File("round-robin.db"));
  std::ifstream in(run_config);
  nlohmann::json tournament = nlohmann::json::parse(in);
  tournament.erase("fitness");
  tournament.erase("search");
  tournament["tournament"] = {{"games", 100}};
  tournament["surrogate"] = {{"game_seconds", 0.05}};
  for (auto& [opponent, strength] :
       std::vector<std::pair<nlohmann::json*, double>>{{&tournament["opponents"][0], 0.6},
                                                       {&tournament["opponents"][1], 0.5},
                                                       {&tournament["opponents"][2], 0.4}}) {
    (*opponent)["surrogate"]["strength"] = strength;
  }
  const std::string tournament_config = dir.File("tournament.json");
  testing::WriteFile(tournament_config, tournament.dump(2));
  const std::string round_robin = dir.File("round-robin.db");
  {
    // Stopped once it has games: 300 games of 50 ms on 4 slots take seconds.
    ChildProcess stopped({integration::kMaster, "tournament", "--config", tournament_config, "--db",
                          round_robin, "--worker-slots", "4"},
                         dir.File("tournament.log"));
    ASSERT_TRUE(WaitFor(
        [&] {
          try {  // the master may still be making the file
            return RunStore::Open(round_robin, RunStore::Mode::kReadOnly).CountJobs("done") > 0;
          } catch (const StoreError&) {
            return false;
          }
        },
        60s))
        << ReadFile(dir.File("tournament.log"));
    stopped.Signal(SIGINT);
    stopped.Wait(30s);
  }
  ASSERT_EQ(
      integration::QueryInt(round_robin, "SELECT value = 'stopped' FROM meta WHERE key = 'state'"),
      1)
      << ReadFile(dir.File("tournament.log"));
  const std::string db = dir.File("run.db");
  const std::string run =
      integration::kMaster + " run --in-process --config " + run_config + " --db " + db;
  const CommandResult refused = RunCommand(run);
  EXPECT_EQ(refused.exit_code, 2) << refused.err;
  EXPECT_NE(refused.err.find("fitness.tournament: "), std::string::npos) << refused.err;
  EXPECT_NE(refused.err.find("the round robin is not finished"), std::string::npos) << refused.err;
  EXPECT_FALSE(std::filesystem::exists(db));

  ASSERT_EQ(RunCommand(integration::kMaster + " tournament --config " + tournament_config +
                       " --db " + round_robin + " --worker-slots 4")
                .exit_code,
            0)
      << "the same command finishes it";
  const CommandResult weighed = RunCommand(run);
  ASSERT_EQ(weighed.exit_code, 0) << weighed.err;
  // Weights 0 are the round robin's own Nash weights, as `table` prints them.
  const CommandResult table =
      RunCommand(integration::kMaster + " table --db " + round_robin + " --format json");
  ASSERT_EQ(table.exit_code, 0) << table.err;
  const nlohmann::json records = nlohmann::json::parse(table.out)["records"];
  const nlohmann::json history = integration::StatusJson(db)["weights"];
  ASSERT_FALSE(history.empty());
  for (size_t o = 0; o < 3; ++o) {
    EXPECT_NEAR(history[0]["weights"][o].get<double>(), records[o]["nash_weight"].get<double>(),
                1e-6)
        << o;
  }
}

// A resume must weigh by the round robin the run started with.
TEST(DynamicWeights, AResumeWithAnotherRoundRobinIsRefused) {
  TempDir dir;
  const std::string tournament = dir.File("round-robin.json");
  testing::WriteFile(tournament, CycleTournament({"A", "B", "C"}, true).dump());
  const std::string config = WriteDynamicConfig(dir, tournament);
  const std::string db = dir.File("run.db");
  ASSERT_EQ(
      RunCommand(integration::kMaster + " run --in-process --config " + config + " --db " + db)
          .exit_code,
      0);
  nlohmann::json changed = CycleTournament({"A", "B", "C"}, true);
  changed["payoff"][0][1] = 2.0;
  changed["payoff"][1][0] = -2.0;
  testing::WriteFile(tournament, changed.dump());
  const CommandResult resume =
      RunCommand(integration::kMaster + " run --in-process --config " + config + " --db " + db);
  EXPECT_EQ(resume.exit_code, 2) << resume.err;
  EXPECT_NE(resume.err.find("is not the round robin this run started with"), std::string::npos)
      << resume.err;
}

}  // namespace
}  // namespace dca
