// The summaries of schema 4 (job_totals, worker_totals, recent_activity, the
// index of failed attempts): what the master keeps as it commits must be what the rows
// themselves add up to. A copy of the database turned back into schema 3 or 2 reads the same
// numbers by scanning the rows; opened read-write it is upgraded to schema 4 with the same
// summaries; and status reads the same in all.
#include <sqlite3.h>

#include <filesystem>
#include <fstream>
#include <map>

#include <gtest/gtest.h>

#include "master/evaluation/sharding.h"
#include "master/query/status.h"
#include "master/query/workers.h"
#include "master/store/run_store.h"
#include "tests/query/fixture.h"
#include "tests/support/process.h"

namespace dca {
namespace {

namespace fs = std::filesystem;

constexpr int kOlderSchemas[] = {2, 3};

// The workers as CSV, without the slots they offered: those are in no row a schema-2 file has.
std::string WorkersWithoutSlots(const RunStore& store) {
  std::vector<WorkerLine> workers = ReadWorkers(store);
  for (WorkerLine& w : workers) {
    w.totals.slots.reset();
  }
  return FormatWorkers(workers, Format::kCsv);
}

// Everything the summaries answer, as one comparable text.
std::string Summary(const fs::path& db) {
  const RunStore store = RunStore::Open(db, RunStore::Mode::kReadOnly);
  std::ostringstream out;
  for (const OutcomeTotals& t : store.LoadOutcomeTotals()) {
    out << "test " << t.test << " opponent " << t.opponent << ": " << t.jobs.total << " "
        << t.jobs.done << " " << t.jobs.failed << " w" << t.wins << " d" << t.draws << " l"
        << t.losses << " sum " << t.goal_diff_sum << " sq " << t.goal_diff_squares << "\n";
  }
  out << WorkersWithoutSlots(store);
  const JobCounts all = store.CountJobsByState();
  out << "all " << all.total << " " << all.done << " " << all.failed << "\n";
  for (int64_t test = -40; test < 5; ++test) {
    const JobCounts of = store.CountJobsByState(test);
    if (of.total > 0) {
      out << "test " << test << " " << of.total << " " << of.done << " " << of.failed << "\n";
    }
  }
  const auto range = store.TestsWithJobs();
  out << "range "
      << (range ? std::to_string(range->first) + "-" + std::to_string(range->second) : "none")
      << "\n";
  // Within RunStore::kRecentMinutes of the last write, as status asks.
  for (const char* since : {"08:15:00.000", "08:20:00.000", "08:29:00.000"}) {
    const std::string at = "2019-07-02T" + std::string(since) + "Z";
    out << "since " << since << ": " << store.CountGamesFinishedSince({at})[0];
    for (const WorkerActivity& w : store.WorkersActiveSince(at)) {
      out << " | " << w.worker << " " << w.leases << " " << w.games << " " << w.games_total << " "
          << w.last_leased_at;
    }
    out << "\n";
  }
  for (const auto& [result, count] : store.CountFailedAttempts()) {
    out << result << " " << count << "\n";
  }
  const WorkerGames games = store.LoadWorkerGames();
  std::map<std::string, std::pair<int64_t, int64_t>> by_worker;  // games, goal differences
  for (const WorkerGames::Game& g : games.games) {
    by_worker[games.workers[static_cast<size_t>(g.worker)]].first += 1;
    by_worker[games.workers[static_cast<size_t>(g.worker)]].second += g.goal_diff;
  }
  for (const auto& [worker, sums] : by_worker) {
    out << "by worker " << worker << ": " << sums.first << " " << sums.second << "\n";
  }
  return out.str();
}

class SummariesTest : public ::testing::Test {
 protected:
  void SetUp() override {
    testing::FixtureWriter w(db_);
    testing::WriteRunningFixture(w);
    // A speculative game of test 3 played and then parked (test 3 became another design
    // point), a duplicate result, and a lease that ends twice (lost, then the worker's failure).
    w.SetTime("08:29:59.000");
    std::vector<int64_t> guess = w.Jobs(3, {4, 3, 2}, 1);
    w.Lease(guess[0], 1, "w1");
    w.Done(guess[0], 1, "w1", 2, 0, 600.0);
    RunStore& store = w.store();
    EvaluationRequest request;
    request.test = 3;
    request.design = DesignPoint({3, 2, 4});
    request.games = 1;
    store.EnsureJobs(ShardTest(testing::FixtureConfig(), request),
                     RunStore::OnConflict::kParkGuesses);
    w.Done(1, 1, "w1", 5, 0, 600.0);  // job 1 is done already: counts for nothing
    w.Lease(guess[1], 1, "w3, rack 2");
    w.End(guess[1], 1, "w3, rack 2", "lost", "lost: worker w3, rack 2 went silent");
    w.End(guess[1], 1, "w3, rack 2", "runner_error", "late failure");
  }

  testing::TempDir dir_;
  fs::path db_ = fs::path(dir_.path()) / "run.db";
};

TEST_F(SummariesTest, WhatTheMasterKeepsIsWhatTheRowsAddUpTo) {
  const std::string kept = Summary(db_);
  EXPECT_NE(kept.find("test -"), std::string::npos) << "no parked job:\n" << kept;
  EXPECT_NE(kept.find("by worker"), std::string::npos) << "no game by worker:\n" << kept;
  EXPECT_EQ(ReadWorkers(RunStore::Open(db_, RunStore::Mode::kReadOnly))[2].totals.slots, 2);
  for (int version : kOlderSchemas) {
    const fs::path old = fs::path(dir_.path()) / ("old" + std::to_string(version) + ".db");
    testing::MakeOlderSchema(db_, old, version);
    ASSERT_EQ(RunStore::Open(old, RunStore::Mode::kReadOnly).schema_version(), version);
    EXPECT_EQ(kept, Summary(old)) << "schema " << version;
    EXPECT_FALSE(ReadWorkers(RunStore::Open(old, RunStore::Mode::kReadOnly))[2].totals.slots);
  }
}

TEST_F(SummariesTest, AnOlderFileIsUpgradedWithTheSameSummaries) {
  for (int version : kOlderSchemas) {
    const fs::path old = fs::path(dir_.path()) / ("old" + std::to_string(version) + ".db");
    testing::MakeOlderSchema(db_, old, version);
    { RunStore upgraded = RunStore::Open(old, RunStore::Mode::kReadWrite); }
    EXPECT_EQ(RunStore::Open(old, RunStore::Mode::kReadOnly).schema_version(),
              RunStore::kSchemaVersion);
    // Recent activity is rebuilt for the last minutes before the upgrade only, so compare what
    // does not depend on it.
    const auto totals = [](const fs::path& db) {
      const RunStore store = RunStore::Open(db, RunStore::Mode::kReadOnly);
      std::ostringstream out;
      for (const OutcomeTotals& t : store.LoadOutcomeTotals()) {
        out << t.test << " " << t.opponent << " " << t.jobs.total << " " << t.jobs.done << " "
            << t.goal_diff_sum << " " << t.goal_diff_squares << "\n";
      }
      out << WorkersWithoutSlots(store);
      return out.str();
    };
    EXPECT_EQ(totals(old), totals(db_)) << "from schema " << version;
  }
}

TEST_F(SummariesTest, StatusReadsTheSameFromSummariesAsFromTheRows) {
  const auto status = [](const fs::path& db) {
    const RunStore store = RunStore::Open(db, RunStore::Mode::kReadOnly);
    return FormatStatus(ReadStatus(store, testing::FixtureNow()), Format::kJson);
  };
  for (int version : kOlderSchemas) {
    const fs::path old = fs::path(dir_.path()) / ("old" + std::to_string(version) + ".db");
    testing::MakeOlderSchema(db_, old, version);
    EXPECT_EQ(status(db_), status(old)) << "schema " << version;
  }
}

// Corrupts the first page of `table` (its root page) past its header.
void CorruptRootPage(const fs::path& db, const std::string& table) {
  int page = 0;
  {
    sqlite3* handle = nullptr;
    ASSERT_EQ(sqlite3_open_v2(db.c_str(), &handle, SQLITE_OPEN_READONLY, nullptr), SQLITE_OK);
    sqlite3_stmt* select = nullptr;
    sqlite3_prepare_v2(handle, "SELECT rootpage FROM sqlite_schema WHERE name = ?1", -1, &select,
                       nullptr);
    sqlite3_bind_text(select, 1, table.c_str(), -1, SQLITE_TRANSIENT);
    ASSERT_EQ(sqlite3_step(select), SQLITE_ROW);
    page = sqlite3_column_int(select, 0);
    sqlite3_finalize(select);
    sqlite3_close(handle);
  }
  std::fstream file(db, std::ios::in | std::ios::out | std::ios::binary);
  file.seekp(static_cast<std::streamoff>(page - 1) * 4096 + 8);
  file << std::string(600, '\x7f');
}

TEST_F(SummariesTest, StatusChecksTheTablesItReadsAndTheMasterTheWholeFile) {
  {
    // Closing leaves the file in rollback mode: every page is in the main file.
    RunStore close = RunStore::Open(db_, RunStore::Mode::kReadWrite);
  }
  const fs::path jobs = fs::path(dir_.path()) / "jobs-damaged.db";
  const fs::path tests = fs::path(dir_.path()) / "tests-damaged.db";
  fs::copy_file(db_, jobs);
  fs::copy_file(db_, tests);
  CorruptRootPage(jobs, "jobs");
  CorruptRootPage(tests, "tests");
  using Check = RunStore::Check;
  EXPECT_NO_THROW(RunStore::Open(jobs, RunStore::Mode::kReadOnly, {}, {}, Check::kStatusTables));
  EXPECT_THROW(RunStore::Open(jobs, RunStore::Mode::kReadOnly), StoreError);
  EXPECT_THROW(RunStore::Open(jobs, RunStore::Mode::kReadWrite), StoreError);
  try {
    RunStore::Open(tests, RunStore::Mode::kReadOnly, {}, {}, Check::kStatusTables);
    ADD_FAILURE() << "a damaged tests table was not refused";
  } catch (const StoreError& e) {
    EXPECT_NE(std::string(e.what()).find("is corrupt"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace dca
