#include "tests/integration/run_checks.h"

#include <signal.h>
#include <sqlite3.h>

#include <chrono>
#include <fstream>
#include <map>
#include <thread>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "tests/support/configs.h"

namespace dca::integration {

std::string WriteSmallConfig(const testing::TempDir& dir, double game_seconds) {
  std::ifstream in(kSource + "/configs/demo.json");
  nlohmann::json config = nlohmann::json::parse(in);
  config["search"] = testing::SmallSearch();
  config["surrogate"] = {{"game_seconds", game_seconds}};
  config["transport"] = {{"heartbeat_ms", 200}, {"liveness", 5}};
  const std::string path = dir.File("config.json");
  testing::WriteFile(path, config.dump(2));
  return path;
}

std::string WriteSmallSequentialConfig(const testing::TempDir& dir, double game_seconds) {
  const std::string path = WriteSmallConfig(dir, game_seconds);
  std::ifstream in(path);
  nlohmann::json config = nlohmann::json::parse(in);
  config["search"] = {
      {"phase1", {{"initial_games", 200}, {"games", 200}}},
      {"phase2",
       {{"reevaluate_games", 400},
        {"games", 400},
        {"tests", 3},
        {"t_start", 0.1},
        {"t_step", 0.03}}},
      {"sequential",
       {{"enabled", true}, {"first_stage", 20}, {"stage", 20}, {"indifference", 0.2}}}};
  testing::WriteFile(path, config.dump(2));
  return path;
}

std::string TestsCsv(const std::string& db) {
  const testing::CommandResult r =
      testing::RunCommand(kMaster + " tests --db " + db + " --format csv");
  EXPECT_EQ(r.exit_code, 0) << r.err;
  return r.out;
}

nlohmann::json StatusJson(const std::string& db) {
  const testing::CommandResult status =
      testing::RunCommand(kMaster + " status --db " + db + " --format json");
  EXPECT_EQ(status.exit_code, 0) << status.err;
  return nlohmann::json::parse(status.out);
}

int KillMasterAt(const testing::TempDir& dir, const std::string& config, const std::string& db,
                 const std::vector<std::string>& kill_points,
                 const std::function<void()>& after_kill) {
  using namespace std::chrono_literals;
  int kills = 0;
  for (const std::string& after : kill_points) {
    const std::string log = dir.File("master-" + std::to_string(kills) + ".log");
    testing::ChildProcess master({kMaster, "run", "--config", config, "--db", db, "--local-workers",
                                  "1", "--worker-slots", "8"},
                                 log);
    if (!testing::WaitFor([&] { return testing::ReadFile(log).find(after) != std::string::npos; },
                          60s)) {
      EXPECT_EQ(master.Wait(60s), 0) << testing::ReadFile(log);
      continue;
    }
    std::this_thread::sleep_for(100ms);
    master.Signal(SIGKILL);
    master.Wait(10s);
    ++kills;
    if (after_kill) {
      after_kill();
    }
  }
  return kills;
}

std::string ReferenceCsv(const testing::TempDir& dir, const std::string& config) {
  const std::string db = dir.File("reference.db");
  const testing::CommandResult r =
      testing::RunCommand(kMaster + " run --in-process --config " + config + " --db " + db);
  EXPECT_EQ(r.exit_code, 0) << r.err;
  return TestsCsv(db);
}

namespace {

// The rows of a two-column integer query, the first column as the key.
std::map<int64_t, int64_t> QueryPairs(sqlite3* db, const std::string& sql) {
  std::map<int64_t, int64_t> rows;
  sqlite3_stmt* statement = nullptr;
  EXPECT_EQ(sqlite3_prepare_v2(db, sql.c_str(), -1, &statement, nullptr), SQLITE_OK) << sql;
  while (sqlite3_step(statement) == SQLITE_ROW) {
    rows[sqlite3_column_int64(statement, 0)] = sqlite3_column_int64(statement, 1);
  }
  sqlite3_finalize(statement);
  return rows;
}

// The jobs condition of a test's own games: those below its game count per opponent. A staged
// test may have speculative ones above it (played or cancelled), which it does not count.
std::string OwnGamesCondition(sqlite3* db) {
  const int64_t opponents = QueryPairs(db, "SELECT 0, COUNT(DISTINCT opponent) FROM jobs").at(0);
  return "game < (SELECT t.games FROM tests t WHERE t.test = jobs.test) / " +
         std::to_string(std::max<int64_t>(opponents, 1));
}

}  // namespace

int64_t QueryInt(const std::string& db_path, const std::string& sql) {
  sqlite3* db = nullptr;
  EXPECT_EQ(sqlite3_open_v2(db_path.c_str(), &db, SQLITE_OPEN_READONLY, nullptr), SQLITE_OK);
  sqlite3_stmt* statement = nullptr;
  EXPECT_EQ(sqlite3_prepare_v2(db, sql.c_str(), -1, &statement, nullptr), SQLITE_OK) << sql;
  const int64_t value =
      sqlite3_step(statement) == SQLITE_ROW ? sqlite3_column_int64(statement, 0) : -1;
  sqlite3_finalize(statement);
  sqlite3_close(db);
  return value;
}

int64_t CountOwnGamesDone(const std::string& db_path) {
  sqlite3* db = nullptr;
  EXPECT_EQ(sqlite3_open_v2(db_path.c_str(), &db, SQLITE_OPEN_READONLY, nullptr), SQLITE_OK);
  const int64_t games = QueryPairs(db, "SELECT 0, COUNT(*) FROM jobs WHERE state = 'done' AND " +
                                           OwnGamesCondition(db))
                            .at(0);
  sqlite3_close(db);
  return games;
}

void ExpectEveryTestHasExactlyItsGames(const std::string& db_path) {
  sqlite3* db = nullptr;
  ASSERT_EQ(sqlite3_open_v2(db_path.c_str(), &db, SQLITE_OPEN_READONLY, nullptr), SQLITE_OK);
  auto query = [&](const std::string& sql) { return QueryPairs(db, sql); };
  const auto games = query("SELECT test, games FROM tests");
  const auto staged = query("SELECT test, stopped != '' FROM tests");
  const std::string own = OwnGamesCondition(db);
  const auto done =
      query("SELECT test, COUNT(*) FROM jobs WHERE state = 'done' AND " + own + " GROUP BY test");
  const auto jobs = query("SELECT test, COUNT(*) FROM jobs WHERE " + own + " GROUP BY test");
  const auto beyond =
      query("SELECT test, COUNT(*) FROM jobs WHERE NOT (" + own + ") GROUP BY test");
  for (const auto& [test, count] : games) {
    if (jobs.count(test) == 0) {
      continue;  // a phase-1 test answered from the cache has no jobs of its own
    }
    EXPECT_EQ(done.count(test) ? done.at(test) : 0, count) << "test " << test;
    EXPECT_EQ(jobs.at(test), count) << "test " << test << " has jobs that are not done";
    if (beyond.count(test) && !staged.at(test)) {
      ADD_FAILURE() << "test " << test << " played all its games yet has " << beyond.at(test)
                    << " more";
    }
  }
  const auto duplicates = query(
      "SELECT 0, COUNT(*) FROM (SELECT test, opponent, game FROM jobs GROUP BY 1, 2, 3 "
      "HAVING COUNT(*) > 1)");
  EXPECT_EQ(duplicates.at(0), 0);
  sqlite3_close(db);
}

void ExpectNoGameLeftRunning(const std::string& db_path) {
  sqlite3* db = nullptr;
  ASSERT_EQ(sqlite3_open_v2(db_path.c_str(), &db, SQLITE_OPEN_READONLY, nullptr), SQLITE_OK);
  EXPECT_EQ(QueryPairs(db, "SELECT 0, COUNT(*) FROM attempts WHERE ended_at IS NULL").at(0), 0)
      << "leases the finished run never ended";
  // A game the master stopped waiting for either finished all the same or was cancelled.
  EXPECT_EQ(QueryPairs(db,
                       "SELECT 0, COUNT(*) FROM jobs WHERE state = 'queued' AND NOT EXISTS "
                       "(SELECT 1 FROM attempts a WHERE a.job = jobs.job AND a.result = "
                       "'cancelled')")
                .at(0),
            0)
      << "queued jobs that no cancel explains";
  sqlite3_close(db);
}

void ExpectLeasesOfKilledMastersEnded(const std::string& db_path) {
  sqlite3* db = nullptr;
  ASSERT_EQ(sqlite3_open_v2(db_path.c_str(), &db, SQLITE_OPEN_READONLY, nullptr), SQLITE_OK);
  EXPECT_GT(QueryPairs(db,
                       "SELECT 0, COUNT(*) FROM attempts WHERE result = 'lost' AND detail = 'the "
                       "master stopped'")
                .at(0),
            0)
      << "no lease was out when the master was killed";
  EXPECT_EQ(QueryPairs(db,
                       "SELECT 0, COUNT(*) FROM attempts WHERE detail = 'the master stopped' AND "
                       "counts <> 0")
                .at(0),
            0)
      << "a master stopping counted against a job";
  sqlite3_close(db);
}

}  // namespace dca::integration
