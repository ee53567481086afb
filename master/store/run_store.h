// The run store: one SQLite file per run holding the effective config, every test, every
// induced constraint and an event log, so a run can stop at any moment and resume. The master
// is the only writer; query commands open the same file read-only while the run goes on.
// docs/schema.md documents the file format.
#pragma once

#include <cstdint>
#include <filesystem>
#include <map>
#include <memory>
#include <optional>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

#include <nlohmann/json.hpp>

#include "common/match.h"
#include "master/search/records.h"

namespace dca {

namespace sqlite {
class Connection;  // the RAII connection of run_store.cpp
}  // namespace sqlite

// Any failure of the store: the file cannot be opened, is not a dca database, was written by
// a newer dca, conflicts with what is being saved, or SQLite reported an error. what() names
// the file.
class StoreError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// One game of a test as the store keeps it. Attempts and failures are derived from the
// attempts table: the number of leases, and of those that failed or were lost.
struct JobRecord {
  int64_t id = 0;
  MatchJob match;
  std::string state = "queued";  // queued, done or failed
  int attempts = 0;
  int failures = 0;
  std::map<int, std::string> leased_to;  // attempt -> worker name
  std::optional<GameOutcome> outcome;    // when done
  std::string worker;                    // whose result counts, when done
};

// Which jobs LoadJobs returns; an empty field matches everything.
struct JobFilter {
  std::optional<int64_t> test;
  std::optional<int> opponent;
  std::optional<std::string> state;   // queued, done or failed
  std::optional<std::string> worker;  // the worker whose result counts
};

// What happened to one lease of a job.
struct AttemptRecord {
  int64_t job = 0;
  int attempt = 0;
  std::string worker;
  std::string result;  // "ok", "lost", "abandoned" or a failure kind
  std::string detail;
};

// The broker's writes, committed together in one transaction (its batching unit).
struct JobWrites {
  struct Done {
    int64_t job = 0;
    int attempt = 0;
    std::string worker;
    GameOutcome outcome;
  };
  std::vector<AttemptRecord> leased;  // result is ignored
  std::vector<AttemptRecord> ended;
  std::vector<Done> done;
  std::vector<int64_t> failed;  // jobs that failed for good
  bool empty() const { return leased.empty() && ended.empty() && done.empty() && failed.empty(); }
};

// One line of the run's event log.
struct StoredEvent {
  int64_t id = 0;
  std::string at;  // ISO-8601 UTC
  std::string level;
  std::string message;
};

// FNV-1a 64 of `text` as 16 lowercase hex digits: the config_hash the store keeps next to the
// config text, so two runs can be compared without parsing their configs.
std::string Fnv1a64Hex(std::string_view text);

class RunStore {
 public:
  enum class Mode {
    kReadWrite,  // creates the file and its schema if missing; the master's mode
    kReadOnly,   // queries: the file must exist and is never created or modified
  };

  static constexpr int kSchemaVersion = 1;                // PRAGMA user_version
  static constexpr uint32_t kApplicationId = 0x44434131;  // PRAGMA application_id, "DCA1"

  // Opens (or, in kReadWrite, creates) the store at `path`. Throws StoreError, leaving the file
  // untouched, if it is not a dca database or was written by a newer schema version.
  static RunStore Open(const std::filesystem::path& path, Mode mode);

  RunStore(RunStore&&) noexcept;
  RunStore& operator=(RunStore&&) noexcept;
  RunStore(const RunStore&) = delete;
  RunStore& operator=(const RunStore&) = delete;
  // Closing a read-write store switches the file back to a rollback journal if no other
  // connection has it open, so a stopped run is one self-contained file that read-only opens
  // need no side files for (best effort, never throws).
  ~RunStore();

  const std::filesystem::path& path() const { return path_; }
  Mode mode() const { return mode_; }

  // The effective config saved by SaveConfig, if any.
  std::optional<nlohmann::json> StoredConfig() const;
  // Stores the config's JSON text and its hash. If a config is stored already, does nothing
  // when it is equal and throws StoreError naming the differing JSON paths when it is not:
  // a run is resumed only with the config it was started with.
  void SaveConfig(const nlohmann::json& effective);

  // Inserts a test. Saving a test index again with identical content is a no-op (a resumed
  // search replays its tests); with different content it throws StoreError.
  void SaveTest(const TestRecord& test);
  // Appends an induced constraint; its id is the order of saving.
  void SaveConstraint(const InducedConstraint& constraint);

  // "running" or "finished"; anything else throws std::invalid_argument.
  void SetState(const std::string& state);
  // Free-form run information for `status` (e.g. "progress": the test being played, "broker":
  // the broker's counters), as JSON text under `key`. Not for keys the store itself uses.
  void PutInfo(const std::string& key, const nlohmann::json& value);
  std::optional<nlohmann::json> Info(const std::string& key) const;
  std::string State() const;

  // Appends to the event log; `level` is free text such as "info", "warn", "error".
  void LogEvent(std::string_view level, std::string_view message);

  std::vector<TestRecord> LoadTests() const;               // ordered by test index
  std::vector<InducedConstraint> LoadConstraints() const;  // ordered by id (saving order)
  std::vector<StoredEvent> LoadEvents() const;             // ordered by id

  // Creates the jobs of a test that are not stored yet (a job is identified by test, opponent
  // and game index) and returns all of them, stored state included, in the given order.
  std::vector<JobRecord> EnsureJobs(const std::vector<MatchJob>& jobs);
  // Jobs matching the filter, ordered by test, opponent and game, with their attempts.
  std::vector<JobRecord> LoadJobs(const JobFilter& filter) const;
  // The job with this id, if any.
  std::optional<JobRecord> LoadJob(int64_t id) const;
  void Commit(const JobWrites& writes);
  // Jobs in the given state, all tests.
  int64_t CountJobs(const std::string& state) const;

 private:
  RunStore(std::filesystem::path path, Mode mode, std::unique_ptr<sqlite::Connection> db);

  // Throws StoreError in kReadOnly mode, naming what was attempted.
  void RequireWritable(const char* what) const;

  std::filesystem::path path_;
  Mode mode_ = Mode::kReadOnly;
  std::unique_ptr<sqlite::Connection> db_;
};

}  // namespace dca
