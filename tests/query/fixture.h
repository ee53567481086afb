// Fixture runs for the query tests, written through RunStore's public API with a fake clock,
// so they follow the schema and every timestamp in them is fixed.
#pragma once

#include <chrono>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "common/config.h"
#include "master/store/run_store.h"

namespace dca::testing {

// 2019-07-02 plus a time of day "08:15:30.125", UTC.
std::chrono::system_clock::time_point At(const std::string& time_of_day);

// The fixture's config: three opponents (HELIOS2018, MT2018, Gliders2013), three elements
// with initial order 4 2 3, two games per opponent in phase 1, phase 2 with two tests.
Config FixtureConfig();

// A store whose clock the test sets.
class FixtureWriter {
 public:
  explicit FixtureWriter(const std::filesystem::path& db);
  void SetTime(const std::string& time_of_day) { *time_ = At(time_of_day); }
  RunStore& store() { return store_; }

  // Creates the jobs of a test (ShardTest of the fixture config) and returns their ids.
  std::vector<int64_t> Jobs(int test, const std::vector<Element>& design, int games);
  void Lease(int64_t job, int attempt, const std::string& worker);
  void End(int64_t job, int attempt, const std::string& worker, const std::string& result,
           const std::string& detail);
  void Done(int64_t job, int attempt, const std::string& worker, int goals_for, int goals_against,
            double duration_s);
  void Failed(int64_t job);
  void Offer(const std::string& worker, int slots);
  // A worker's hello (its row in the workers table) and its quarantine.
  void Hello(const std::string& worker, bool authenticated, const std::string& host);
  void Quarantine(const std::string& worker, const std::string& reason);

 private:
  std::shared_ptr<std::chrono::system_clock::time_point> time_;
  Config config_;
  RunStore store_;
};

// The time the query tests ask for the status: 08:30:00.000.
std::chrono::system_clock::time_point FixtureNow();

// A run in the middle of phase 1, test 2, written up to 08:29:58: 18 games of three tests,
// with lost leases, an abandoned game, a game that failed for good, open leases, a worker
// name with a comma, failure details with quotes, and info "progress" and "broker".
void WriteRunningFixture(FixtureWriter& writer);

// A copy of `from` as an older dca wrote it: the same rows, no summaries (schema 3), and no
// lease tokens or workers table either (schema 2).
void MakeOlderSchema(const std::filesystem::path& from, const std::filesystem::path& to,
                     int version);

// A finished run played in-process (tests and constraints, no games), phases 1 and 2.
void WriteFinishedFixture(FixtureWriter& writer);

}  // namespace dca::testing
