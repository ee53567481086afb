// dca-master evaluate, table and tournament end to end: the real binaries with a local worker,
// on the surrogate with known strengths, so every number can be checked against the model's
// exact expectations. Also resume after kill -9 and SIGTERM (the same table as an uninterrupted
// run, no job twice), the weights file, and the usage errors (exit 2 before anything is
// written).
#include <signal.h>
#include <sqlite3.h>

#include <cmath>
#include <filesystem>
#include <fstream>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "common/config.h"
#include "common/surrogate.h"
#include "tests/support/process.h"

namespace dca {
namespace {

using namespace std::chrono_literals;
using nlohmann::json;
using testing::ChildProcess;
using testing::CommandResult;
using testing::ReadFile;
using testing::RunCommand;
using testing::TempDir;
using testing::WaitFor;

const std::string kMaster = DCA_MASTER_BINARY;

// Four opponents with the same goal lines and strengths 0.1 .. 1.0, four variants: three of a
// fixed strength and one design point.
json SmallConfig(double game_seconds, int games) {
  json opponents = json::array();
  const std::vector<std::pair<std::string, double>> teams = {
      {"Weak", 0.1}, {"Mid", 0.4}, {"Strong", 0.7}, {"Top", 1.0}};
  for (const auto& [name, strength] : teams) {
    opponents.push_back(
        {{"name", name},
         {"surrogate",
          {{"goals_for", {1.0, 5.0}}, {"goals_against", {5.0, 1.0}}, {"strength", strength}}}});
  }
  return {{"run", {{"name", "batch"}, {"seed", 11}}},
          {"design", {{"initial", {11, 2, 3, 10, 9, 6, 4, 5, 7, 8}}}},
          {"opponents", opponents},
          {"evaluation", {{"kind", "surrogate"}}},
          {"surrogate", {{"game_seconds", game_seconds}}},
          {"transport", {{"heartbeat_ms", 200}}},
          {"search",
           {{"phase1", {{"initial_games", 4}, {"games", 2}}}, {"phase2", {{"enabled", false}}}}},
          {"evaluate",
           {{"games", games},
            {"variants",
             {{{"name", "v1"}, {"surrogate", {{"strength", 0.2}}}},
              {{"name", "v2"}, {"surrogate", {{"strength", 0.5}}}},
              {{"name", "v3"}, {"surrogate", {{"strength", 0.8}}}},
              {{"name", "paper"}, {"design", {5, 4, 2, 3, 7, 6, 8, 10, 11, 9}}}}}}},
          {"tournament", {{"games", games}}}};
}

std::string Write(const TempDir& dir, const std::string& name, const json& config) {
  const std::string path = dir.File(name);
  testing::WriteFile(path, config.dump(2));
  return path;
}

int64_t Scalar(const std::string& db_path, const std::string& sql) {
  sqlite3* db = nullptr;
  EXPECT_EQ(sqlite3_open_v2(db_path.c_str(), &db, SQLITE_OPEN_READONLY, nullptr), SQLITE_OK);
  sqlite3_stmt* statement = nullptr;
  EXPECT_EQ(sqlite3_prepare_v2(db, sql.c_str(), -1, &statement, nullptr), SQLITE_OK) << sql;
  int64_t value = -1;
  if (sqlite3_step(statement) == SQLITE_ROW) {
    value = sqlite3_column_int64(statement, 0);
  }
  sqlite3_finalize(statement);
  sqlite3_close(db);
  return value;
}

// Done games while the master writes: -1 while the file is not there or is locked.
int64_t DoneSoFar(const std::string& db_path) {
  sqlite3* db = nullptr;
  int64_t value = -1;
  if (sqlite3_open_v2(db_path.c_str(), &db, SQLITE_OPEN_READONLY, nullptr) == SQLITE_OK) {
    sqlite3_stmt* statement = nullptr;
    if (sqlite3_prepare_v2(db, "SELECT COUNT(*) FROM jobs WHERE state = 'done'", -1, &statement,
                           nullptr) == SQLITE_OK &&
        sqlite3_step(statement) == SQLITE_ROW) {
      value = sqlite3_column_int64(statement, 0);
    }
    sqlite3_finalize(statement);
  }
  sqlite3_close(db);
  return value;
}

// Every job done exactly once: as many jobs as the plan has, no (test, opponent, game) twice,
// one counted attempt per job.
void ExpectEveryJobOnce(const std::string& db, int64_t expected_jobs) {
  EXPECT_EQ(Scalar(db, "SELECT COUNT(*) FROM jobs"), expected_jobs);
  EXPECT_EQ(Scalar(db, "SELECT COUNT(*) FROM jobs WHERE state = 'done'"), expected_jobs);
  EXPECT_EQ(Scalar(db, "SELECT COUNT(*) FROM (SELECT DISTINCT test, opponent, game FROM jobs)"),
            expected_jobs);
  EXPECT_EQ(Scalar(db, "SELECT COUNT(*) FROM attempts WHERE result = 'ok'"), expected_jobs);
}

TEST(BatchEndToEnd, EvaluateOrdersVariantsByStrengthAndMatchesTheModel) {
  TempDir dir;
  const json document = SmallConfig(0.0, 300);
  const std::string config = Write(dir, "config.json", document);
  const std::string db = dir.File("batch.db");
  const CommandResult r = RunCommand(kMaster + " evaluate --config " + config + " --db " + db +
                                     " --format json --worker-slots 8");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const json table = json::parse(r.out);
  ASSERT_EQ(table.size(), 4u);

  const Config parsed = ParseConfig(document, dir.path());
  const SurrogateModel model(parsed.surrogate, parsed.opponents);
  for (size_t v = 0; v < 4; ++v) {
    const json& row = table[v];
    const BatchVariant& variant = parsed.evaluate->variants[v];
    EXPECT_EQ(row["variant"], variant.name);
    ASSERT_EQ(row["opponents"].size(), 4u);
    for (size_t o = 0; o < 4; ++o) {
      const json& cell = row["opponents"][o];
      EXPECT_EQ(cell["games"], 300);
      EXPECT_EQ(cell["wins"].get<int>() + cell["draws"].get<int>() + cell["losses"].get<int>(),
                300);
      const double truth =
          variant.strength ? model.TrueGoalDiffAtStrength(*variant.strength, static_cast<int>(o))
                           : model.TrueGoalDiff(variant.design, static_cast<int>(o));
      EXPECT_NEAR(cell["goal_diff"].get<double>(), truth, 5 * cell["std_error"].get<double>())
          << variant.name << " against " << cell["opponent"];
    }
  }
  // The ordering of the fitness follows the strengths.
  EXPECT_LT(table[0]["fitness"]["goal_diff"], table[1]["fitness"]["goal_diff"]);
  EXPECT_LT(table[1]["fitness"]["goal_diff"], table[2]["fitness"]["goal_diff"]);
  ExpectEveryJobOnce(db, 4 * 4 * 300);

  // The stored tests hold the same fitness, and `table` reads the same file read-only.
  const CommandResult tests = RunCommand(kMaster + " tests --db " + db + " --format json");
  ASSERT_EQ(tests.exit_code, 0) << tests.err;
  EXPECT_EQ(json::parse(tests.out)[2]["goal_diff"], table[2]["fitness"]["goal_diff"]);
  const CommandResult again = RunCommand(kMaster + " table --db " + db + " --format json");
  ASSERT_EQ(again.exit_code, 0) << again.err;
  EXPECT_EQ(again.out, r.out);
  // A second evaluate of the finished batch plays nothing and says so.
  const CommandResult finished =
      RunCommand(kMaster + " evaluate --config " + config + " --db " + db + " --format csv");
  ASSERT_EQ(finished.exit_code, 0) << finished.err;
  EXPECT_NE(finished.out.find("batch already finished"), std::string::npos) << finished.out;
  ExpectEveryJobOnce(db, 4 * 4 * 300);
  // A search refuses the file.
  const CommandResult search = RunCommand(kMaster + " run --config " + config + " --db " + db);
  EXPECT_EQ(search.exit_code, 1);
  EXPECT_NE(search.err.find("holds a batch evaluation, not a search"), std::string::npos)
      << search.err;
}

TEST(BatchEndToEnd, ADesignPointAloneWithoutADatabase) {
  TempDir dir;
  const json document = SmallConfig(0.0, 300);
  const std::string config = Write(dir, "config.json", document);
  const std::string design = "5 4 2 3 7 6 8 10 11 9";
  const CommandResult r = RunCommand(kMaster + " evaluate --config " + config + " --design '" +
                                     design + "' --games 400 --format json");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const json table = json::parse(r.out);
  ASSERT_EQ(table.size(), 1u);
  EXPECT_EQ(table[0]["variant"], "design");
  EXPECT_EQ(table[0]["design"], json({5, 4, 2, 3, 7, 6, 8, 10, 11, 9}));
  EXPECT_EQ(table[0]["fitness"]["games"], 4 * 400);
  const Config parsed = ParseConfig(document, dir.path());
  const SurrogateModel model(parsed.surrogate, parsed.opponents);
  const DesignPoint point = DesignPoint::Parse(design, parsed.elements);
  EXPECT_NEAR(table[0]["fitness"]["goal_diff"].get<double>(), model.TrueFitness(point),
              5 * table[0]["fitness"]["std_error"].get<double>());
  // Nothing is left in the config's folder.
  EXPECT_EQ(std::distance(std::filesystem::directory_iterator(dir.path()),
                          std::filesystem::directory_iterator()),
            1);
}

TEST(BatchEndToEnd, TournamentWeightsFollowTheStrengths) {
  TempDir dir;
  const json document = SmallConfig(0.0, 300);
  const std::string config = Write(dir, "config.json", document);
  const std::string db = dir.File("tournament.db");
  const std::string weights = dir.File("weights.json");
  const CommandResult r = RunCommand(kMaster + " tournament --config " + config + " --db " + db +
                                     " --format json --worker-slots 8 --write-weights " + weights);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const json t = json::parse(r.out);
  EXPECT_TRUE(t["complete"]);
  const Config parsed = ParseConfig(document, dir.path());
  const SurrogateModel model(parsed.surrogate, parsed.opponents);
  for (int i = 0; i < 4; ++i) {
    for (int j = 0; j < 4; ++j) {
      if (i == j) {
        EXPECT_TRUE(t["payoff"][i][j].is_null());
        continue;
      }
      EXPECT_EQ(t["games"][i][j], 300);
      // Each game counts for both teams, mirrored: exactly antisymmetric.
      EXPECT_EQ(t["payoff"][i][j].get<double>(), -t["payoff"][j][i].get<double>());
      EXPECT_NEAR(t["payoff"][i][j].get<double>(), model.TrueDuelGoalDiff(i, j),
                  5 * t["std_error"][i][j].get<double>());
    }
  }
  // Strengths rise with the index: so do the points weights; Nash puts all on the strongest,
  // which beats every other team.
  const json& records = t["records"];
  for (int i = 0; i + 1 < 4; ++i) {
    EXPECT_LT(records[i]["points_weight"], records[i + 1]["points_weight"]);
    EXPECT_LE(records[i]["nash_weight"], records[i + 1]["nash_weight"]);
    EXPECT_EQ(records[i]["games"], 3 * 300);
  }
  EXPECT_NEAR(records[3]["nash_weight"].get<double>(), 1.0, 1e-6);
  double sum = 0.0;
  for (const json& record : records) {
    sum += record["points_weight"].get<double>();
  }
  EXPECT_NEAR(sum, 1.0, 1e-12);
  ExpectEveryJobOnce(db, 6 * 300);

  // The weights file is the config's opponents with the points weights: a search takes it.
  const json fragment = json::parse(ReadFile(weights));
  ASSERT_EQ(fragment["opponents"].size(), 4u);
  json search = document;
  search["opponents"] = fragment["opponents"];
  const Config with_weights = ParseConfig(search, dir.path());
  for (int i = 0; i < 4; ++i) {
    EXPECT_EQ(with_weights.opponents[i].weight, records[i]["points_weight"].get<double>());
    EXPECT_EQ(with_weights.opponents[i].name, records[i]["team"]);
  }
  // It is not replaced without --force (exit 2, before anything runs), and is with it.
  const CommandResult refused = RunCommand(kMaster + " tournament --config " + config + " --db " +
                                           db + " --write-weights " + weights + " --weights nash");
  EXPECT_EQ(refused.exit_code, 2);
  EXPECT_NE(refused.err.find("--write-weights"), std::string::npos) << refused.err;
  EXPECT_EQ(json::parse(ReadFile(weights)), fragment);
  const CommandResult forced =
      RunCommand(kMaster + " tournament --config " + config + " --db " + db + " --write-weights " +
                 weights + " --weights nash --force");
  ASSERT_EQ(forced.exit_code, 0) << forced.err;
  const json nash = json::parse(ReadFile(weights));
  EXPECT_NEAR(nash["opponents"][3]["weight"].get<double>(), 1.0, 1e-6);
  EXPECT_EQ(nash["opponents"][0]["weight"].get<double>(), 0.0);
}

TEST(BatchEndToEnd, EvaluateResumesAfterKillMinus9WithTheSameTable) {
  TempDir dir;
  const std::string config = Write(dir, "config.json", SmallConfig(0.004, 120));
  const std::string reference = dir.File("reference.db");
  const CommandResult full = RunCommand(kMaster + " evaluate --config " + config + " --db " +
                                        reference + " --format csv --worker-slots 4");
  ASSERT_EQ(full.exit_code, 0) << full.err;

  const std::string db = dir.File("batch.db");
  int kills = 0;
  for (const std::string after : {"variant v1 (1/4)", "resuming", "variant v3 (3/4)"}) {
    const std::string log = dir.File("master-" + std::to_string(kills) + ".log");
    ChildProcess master({kMaster, "evaluate", "--config", config, "--db", db, "--format", "csv",
                         "--worker-slots", "4"},
                        log);
    if (!WaitFor([&] { return ReadFile(log).find(after) != std::string::npos; }, 60s)) {
      EXPECT_EQ(master.Wait(60s), 0) << ReadFile(log);
      continue;
    }
    master.Signal(SIGKILL);
    master.Wait(60s);  // a loaded machine can take seconds to end it
    ++kills;
  }
  EXPECT_GE(kills, 2);
  const CommandResult last = RunCommand(kMaster + " evaluate --config " + config + " --db " + db +
                                        " --format csv --worker-slots 4");
  ASSERT_EQ(last.exit_code, 0) << last.err;
  EXPECT_EQ(last.out, full.out);
  ExpectEveryJobOnce(db, 4 * 4 * 120);
}

TEST(BatchEndToEnd, TournamentResumesAfterSigtermWithTheSameTables) {
  TempDir dir;
  const std::string config = Write(dir, "config.json", SmallConfig(0.004, 200));
  const CommandResult full = RunCommand(kMaster + " tournament --config " + config + " --db " +
                                        dir.File("ref.db") + " --format csv --worker-slots 4");
  ASSERT_EQ(full.exit_code, 0) << full.err;

  const std::string db = dir.File("tournament.db");
  const std::string log = dir.File("master.log");
  {
    ChildProcess master({kMaster, "tournament", "--config", config, "--db", db, "--format", "csv",
                         "--worker-slots", "4"},
                        log);
    ASSERT_TRUE(WaitFor([&] { return DoneSoFar(db) > 100; }, 60s)) << ReadFile(log);
    master.Signal(SIGTERM);
    EXPECT_EQ(master.Wait(20s), 0) << ReadFile(log);
  }
  EXPECT_NE(ReadFile(log).find("Resume with the same command"), std::string::npos) << ReadFile(log);
  const int64_t done = Scalar(db, "SELECT COUNT(*) FROM jobs WHERE state = 'done'");
  EXPECT_LT(done, 6 * 200) << "the tournament ended before the signal";
  const CommandResult last = RunCommand(kMaster + " tournament --config " + config + " --db " + db +
                                        " --format csv --worker-slots 4");
  ASSERT_EQ(last.exit_code, 0) << last.err;
  EXPECT_EQ(last.out, full.out);
  ExpectEveryJobOnce(db, 6 * 200);
}

TEST(BatchEndToEnd, UsageErrorsExitTwoNamingTheArgumentAndWriteNothing) {
  TempDir dir;
  json document = SmallConfig(0.0, 10);
  const std::string config = Write(dir, "config.json", document);
  const std::string db = dir.File("never.db");
  struct Case {
    std::string args;
    std::string names;
  };
  json misspelt = document;
  misspelt["evaluate"]["variants"][1]["surogate"] =
      misspelt["evaluate"]["variants"][1]["surrogate"];
  const std::string misspelt_config = Write(dir, "misspelt.json", misspelt);
  json no_strength = document;
  no_strength["opponents"][2]["surrogate"].erase("strength");
  no_strength.erase("tournament");
  const std::string no_strength_config = Write(dir, "no-strength.json", no_strength);
  json strong = document;
  strong["evaluate"]["variants"][0]["surrogate"]["strength"] = 1.5;
  const std::string strong_config = Write(dir, "strong.json", strong);
  const std::vector<Case> cases = {
      {"evaluate --config " + config + " --db " + db + " --design '1 2 3'", "--design"},
      {"evaluate --config " + config + " --db " + db + " --design '11 2 3 10 9 6 4 5 7 99'",
       "--design"},
      {"evaluate --config " + config + " --db " + db + " --games 1", "--games"},
      {"evaluate --config " + config + " --db " + db + " --games many", "--games"},
      {"evaluate --config " + config + " --db " + db + " --format dot", "--format"},
      {"tournament --config " + config + " --db " + db + " --games 0", "--games"},
      {"tournament --config " + config + " --db " + db + " --weights elo", "--weights"},
      {"evaluate --config " + misspelt_config + " --db " + db,
       "evaluate.variants[1].surogate: unknown key"},
      {"evaluate --config " + strong_config + " --db " + db,
       "evaluate.variants[0].surrogate.strength: must lie within"},
      {"tournament --config " + no_strength_config + " --db " + db,
       "opponents[2].surrogate.strength: missing"},
  };
  for (const Case& c : cases) {
    const CommandResult r = RunCommand(kMaster + " " + c.args);
    EXPECT_EQ(r.exit_code, 2) << c.args << "\n" << r.err;
    EXPECT_NE(r.err.find(c.names), std::string::npos) << c.args << "\n" << r.err;
    EXPECT_FALSE(std::filesystem::exists(db)) << c.args;
  }
  // table on a search database says what to use instead.
  const CommandResult search = RunCommand(kMaster + " run --in-process --config " + config +
                                          " --db " + dir.File("search.db"));
  ASSERT_EQ(search.exit_code, 0) << search.err;
  const CommandResult table = RunCommand(kMaster + " table --db " + dir.File("search.db"));
  EXPECT_EQ(table.exit_code, 2);
  EXPECT_NE(table.err.find("dca-master tests"), std::string::npos) << table.err;
  // and evaluate refuses to add a batch to it.
  const CommandResult mixed =
      RunCommand(kMaster + " evaluate --config " + config + " --db " + dir.File("search.db"));
  EXPECT_EQ(mixed.exit_code, 1);
  EXPECT_NE(mixed.err.find("holds a search, not a batch evaluation"), std::string::npos)
      << mixed.err;
}

}  // namespace
}  // namespace dca
