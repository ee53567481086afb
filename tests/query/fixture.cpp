#include "tests/query/fixture.h"

#include <sqlite3.h>

#include <stdexcept>

#include <nlohmann/json.hpp>

#include "master/evaluation/sharding.h"

namespace dca::testing {

namespace {

void Exec(const std::filesystem::path& db, const std::string& sql) {
  sqlite3* handle = nullptr;
  char* error = nullptr;
  const bool ok = sqlite3_open(db.c_str(), &handle) == SQLITE_OK &&
                  sqlite3_exec(handle, sql.c_str(), nullptr, nullptr, &error) == SQLITE_OK;
  const std::string message = error ? error : handle ? sqlite3_errmsg(handle) : "cannot open";
  sqlite3_free(error);
  sqlite3_close(handle);
  if (!ok) {
    throw std::runtime_error(db.string() + ": " + sql + ": " + message);
  }
}

}  // namespace

void MakeOlderSchema(const std::filesystem::path& from, const std::filesystem::path& to,
                     int version) {
  std::filesystem::copy_file(from, to);
  Exec(to,
       "DROP TABLE job_totals; DROP TABLE worker_totals; "
       "DROP TABLE recent_activity; DROP INDEX attempts_unsuccessful; "
       "ALTER TABLE jobs DROP COLUMN retried_after;");
  if (version == 2) {
    Exec(to,
         "ALTER TABLE attempts DROP COLUMN lease; ALTER TABLE attempts DROP COLUMN counts; "
         "DROP TABLE workers;");
  }
  Exec(to, "PRAGMA user_version = " + std::to_string(version));
}

std::chrono::system_clock::time_point At(const std::string& time_of_day) {
  const auto time = ParseTimestamp("2019-07-02T" + time_of_day + "Z");
  if (!time) {
    throw std::invalid_argument("bad fixture time " + time_of_day);
  }
  return *time;
}

std::chrono::system_clock::time_point FixtureNow() {
  return At("08:30:00.000");
}

Config FixtureConfig() {
  const nlohmann::json document = nlohmann::json::parse(R"({
    "run": {"name": "fixture", "seed": 7},
    "design": {"elements": [2, 3, 4], "initial": [4, 2, 3]},
    "opponents": [
      {"name": "HELIOS2018", "weight": 1.0,
       "surrogate": {"goals_for": [0.0, 0.4], "goals_against": [14.3, 0.0]}},
      {"name": "MT2018", "weight": 0.6,
       "surrogate": {"goals_for": [0.0, 1.5], "goals_against": [8.0, 0.0]}},
      {"name": "Gliders2013", "weight": 0.3,
       "surrogate": {"goals_for": [0.0, 2.2], "goals_against": [4.5, 0.0]}}
    ],
    "evaluation": {"kind": "surrogate"},
    "surrogate": {"role_weights": {"2": 1.0, "3": 0.5, "4": 0.25}},
    "search": {
      "phase1": {"initial_games": 2, "games": 2},
      "phase2": {"reevaluate_games": 4, "games": 2, "tests": 2, "t_start": 0.1, "t_step": 0.05}
    }
  })");
  return ParseConfig(document, ".");
}

FixtureWriter::FixtureWriter(const std::filesystem::path& db)
    : time_(std::make_shared<std::chrono::system_clock::time_point>(At("08:00:00.000"))),
      config_(FixtureConfig()),
      store_(RunStore::Open(db, RunStore::Mode::kReadWrite, [time = time_] { return *time; })) {}

std::vector<int64_t> FixtureWriter::Jobs(int test, const std::vector<Element>& design, int games) {
  EvaluationRequest request;
  request.test = test;
  request.design = DesignPoint(design);
  request.games = games;
  std::vector<int64_t> ids;
  for (const JobRecord& job : store_.EnsureJobs(ShardTest(config_, request))) {
    ids.push_back(job.id);
  }
  return ids;
}

void FixtureWriter::Lease(int64_t job, int attempt, const std::string& worker) {
  JobWrites writes;
  writes.leased.push_back({job, attempt, worker, "", "", "lease-" + std::to_string(job), false});
  store_.Commit(writes);
}

void FixtureWriter::End(int64_t job, int attempt, const std::string& worker,
                        const std::string& result, const std::string& detail) {
  JobWrites writes;
  // As the broker counts them: what neither the master nor a stopping worker chose.
  const bool counts = result != "ok" && result != "abandoned" && result != "cancelled";
  writes.ended.push_back({job, attempt, worker, result, detail, "", counts});
  store_.Commit(writes);
}

void FixtureWriter::Done(int64_t job, int attempt, const std::string& worker, int goals_for,
                         int goals_against, double duration_s) {
  JobWrites writes;
  writes.ended.push_back({job, attempt, worker, "ok", "", "", false});
  writes.done.push_back({job, attempt, worker, {goals_for, goals_against, duration_s}});
  store_.Commit(writes);
}

void FixtureWriter::Offer(const std::string& worker, int slots) {
  JobWrites writes;
  writes.offers.push_back({worker, slots});
  store_.Commit(writes);
}

void FixtureWriter::Hello(const std::string& worker, bool authenticated, const std::string& host) {
  JobWrites writes;
  writes.seen.push_back({worker, authenticated, host});
  store_.Commit(writes);
}

void FixtureWriter::Quarantine(const std::string& worker, const std::string& reason) {
  JobWrites writes;
  writes.quarantined.push_back({worker, reason});
  store_.Commit(writes);
}

void FixtureWriter::Failed(int64_t job) {
  JobWrites writes;
  writes.failed.push_back(job);
  store_.Commit(writes);
}

namespace {

TestRecord Test(int index, int phase, const std::vector<Element>& design, Fitness fitness,
                const std::string& mark, const std::string& note) {
  TestRecord test;
  test.index = index;
  test.phase = phase;
  test.design = DesignPoint(design);
  test.fitness = fitness;
  test.mark = mark;
  test.note = note;
  return test;
}

}  // namespace

void WriteRunningFixture(FixtureWriter& w) {
  RunStore& store = w.store();
  store.SaveConfig(FixtureConfig().effective);

  // Test 0, the initial design point: six games, all on w1.
  w.SetTime("08:00:01.000");
  const std::vector<int64_t> t0 = w.Jobs(0, {4, 2, 3}, 2);
  w.SetTime("08:00:02.000");
  w.Offer("w1", 4);
  for (int64_t job : t0) {
    w.Lease(job, 1, "w1");
  }
  const int scores[6][2] = {{0, 3}, {1, 2}, {2, 2}, {1, 0}, {3, 1}, {2, 0}};
  const double durations[6] = {600.5, 600.0, 598.25, 601.0, 600.125, 599.0};
  w.SetTime("08:00:30.000");
  for (size_t i = 0; i < t0.size(); ++i) {
    w.Done(t0[i], 1, "w1", scores[i][0], scores[i][1], durations[i]);
  }
  w.SetTime("08:01:00.000");
  store.SaveTest(Test(0, 1, {4, 2, 3}, {-1.5, 0.5, 0.8, 6}, "*", "initial design point"));

  // Test 1: w2 goes silent with three leases, w1 plays them again.
  w.SetTime("08:05:00.000");
  const std::vector<int64_t> t1 = w.Jobs(1, {2, 4, 3}, 2);
  w.Offer("w2", 4);
  for (size_t i = 0; i < t1.size(); ++i) {
    w.Lease(t1[i], 1, i < 3 ? "w1" : "w2");
  }
  w.SetTime("08:10:00.000");
  for (size_t i = 0; i < 3; ++i) {
    w.Done(t1[i], 1, "w1", 1, 1, 600.0);
  }
  for (size_t i = 3; i < 6; ++i) {
    w.End(t1[i], 1, "w2", "lost", "lost: worker w2 went silent");
  }
  store.LogEvent("warn", "worker w2 went silent");
  w.SetTime("08:10:05.000");
  for (size_t i = 3; i < 6; ++i) {
    w.Lease(t1[i], 2, "w1");
  }
  w.SetTime("08:13:00.000");
  for (size_t i = 3; i < 6; ++i) {
    w.Done(t1[i], 2, "w1", 2, 1, 599.5);
  }
  w.SetTime("08:14:00.000");
  store.SaveTest(Test(1, 1, {2, 4, 3}, {-0.5, 0.4, 1.2, 6}, "*", "insert 4 at rank 2"));
  store.SaveConstraint({{2, 4}, 1, 0, 1.0, 0.5, true});

  // Test 2, under way: done, failed for good, abandoned and re-leased, failed and re-leased.
  w.SetTime("08:18:00.000");
  const std::vector<int64_t> t2 = w.Jobs(2, {2, 3, 4}, 2);
  const std::string w3 = "w3, rack 2";
  w.Offer(w3, 2);
  w.Lease(t2[0], 1, "w1");
  w.Lease(t2[1], 1, "w1");
  w.Lease(t2[2], 1, w3);
  w.Lease(t2[3], 1, w3);
  w.Lease(t2[4], 1, "w2");
  w.Lease(t2[5], 1, "w2");
  w.SetTime("08:20:00.000");
  w.Done(t2[0], 1, "w1", 0, 0, 600.0);
  w.End(t2[4], 1, "w2", "runner_error", "runner_error: rcssserver exited with code 1");
  w.SetTime("08:21:00.000");
  w.Lease(t2[4], 2, "w2");
  w.SetTime("08:22:00.000");
  w.End(t2[4], 2, "w2", "timeout",
        "timeout: no \"Waiting after end of match\" within 900 s, killed");
  w.SetTime("08:22:30.000");
  w.Lease(t2[4], 3, "w2");
  w.SetTime("08:23:00.000");
  w.End(t2[4], 3, "w2", "runner_error", "runner_error: rcssserver exited with code 1");
  w.Failed(t2[4]);
  w.End(t2[5], 1, "w2", "runner_error", "player 7 died");
  store.LogEvent("error", "job 17 (test 2, opponent 2, game 0) failed 3 times");
  w.SetTime("08:24:00.000");
  w.End(t2[2], 1, w3, "abandoned", "abandoned: worker stopping");
  w.SetTime("08:26:00.000");
  w.Done(t2[3], 1, w3, 4, 1, 600.75);
  w.SetTime("08:28:00.000");
  w.Lease(t2[5], 2, w3);
  w.SetTime("08:29:30.000");
  w.Done(t2[1], 1, "w1", 1, 3, 601.5);
  w.SetTime("08:29:50.000");
  w.Lease(t2[2], 2, "w1");
  w.SetTime("08:29:58.000");
  store.PutInfo(
      "progress",
      {{"test", 2}, {"phase", 1}, {"design", "2 3 4"}, {"games_done", 3}, {"games_asked", 6}});
  store.PutInfo("broker", {{"workers", 2},
                           {"slots", 8},
                           {"busy", 2},
                           {"results", 15},
                           {"duplicates", 1},
                           {"malformed", 0},
                           {"lost_leases", 3},
                           {"failures", 5},
                           {"slot_seconds", 1000.0},
                           {"busy_slot_seconds", 873.5}});
}

void WriteFinishedFixture(FixtureWriter& w) {
  RunStore& store = w.store();
  store.SaveConfig(FixtureConfig().effective);
  w.SetTime("08:01:00.000");
  store.SaveTest(Test(0, 1, {4, 2, 3}, {-1.5, 0.5, 0.8, 6}, "*", "initial design point"));
  w.SetTime("08:02:00.000");
  store.SaveTest(Test(1, 1, {2, 4, 3}, {-0.5, 0.4, 1.2, 6}, "*", "insert 4 at rank 2"));
  store.SaveConstraint({{2, 4}, 1, 0, 1.0, 0.5, true});
  w.SetTime("08:03:00.000");
  store.SaveTest(Test(2, 2, {2, 4, 3}, {-0.25, 0.125, 1.5, 12}, "*", "re-evaluation of test 1"));
  w.SetTime("08:04:00.000");
  TestRecord annealed =
      Test(3, 2, {2, 3, 4}, {0.1 + 0.2, 0.25, 1.75, 6}, "*", "insert 3 at rank 2");
  annealed.temperature = 0.1;
  annealed.acceptance = 1.0;
  store.SaveTest(annealed);
  w.SetTime("08:05:00.000");
  store.SetState("finished");
}

}  // namespace dca::testing
