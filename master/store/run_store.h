// The run store: one SQLite file per run holding the effective config, every test, every
// induced constraint and an event log, so a run can stop at any moment and resume. The master
// is the only writer; query commands open the same file read-only while the run goes on.
// docs/schema.md documents the file format.
#pragma once

#include <chrono>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <stdexcept>
#include <string>
#include <string_view>
#include <utility>
#include <variant>
#include <vector>

#include <nlohmann/json.hpp>

#include "common/match.h"
#include "common/statistics.h"
#include "master/search/records.h"

namespace dca {

namespace sqlite {
class Connection;  // the RAII connection of store_support.h
}  // namespace sqlite

class RunLock;  // master/store/run_lock.h

// Any failure of the store: the file cannot be opened, is not a dca database, was written by
// a newer dca, conflicts with what is being saved, or SQLite reported an error. what() names
// the file.
class StoreError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// What happened to one lease of a job.
struct AttemptRecord {
  int64_t job = 0;
  int attempt = 0;
  std::string worker;  // the worker's identity (docs/protocol.md, identities)
  std::string result;  // "ok", "lost", "abandoned" or a failure kind
  std::string detail;
  std::string lease;    // the lease token, when leased
  bool counts = false;  // when ended: the attempt counts against transport.max_attempts
};

// A lease of a job that ended with its worker's death: the worker went silent while holding
// it. `death` tells the deaths apart, so that the games lost together are known.
struct JobLoss {
  std::string worker;
  std::string death;
};

// Whether an ended attempt was lost to its worker's death (the broker's "lost: worker W went
// silent"), not to a master that stopped; and the same as SQL over the attempts table.
bool IsWorkerDeath(const std::string& result, const std::string& detail);
inline constexpr const char* kWorkerDeathSql = "result = 'lost' AND detail LIKE 'lost: worker %'";

// One game of a test as the store keeps it. Attempts and failures are derived from the
// attempts table: the number of leases, and of those that failed. Lost leases never count as
// failures; they are the job's losses, which the poison rule reads (master/broker/poison.h).
struct JobRecord {
  int64_t id = 0;
  MatchJob match;
  std::string state = "queued";  // queued, done or failed
  int attempts = 0;
  int failures = 0;
  std::map<int, std::string> leased_to;     // attempt -> worker identity
  std::map<int, std::string> lease_tokens;  // attempt -> its lease token (none before schema 3)
  std::optional<GameOutcome> outcome;       // when done
  std::string worker;                       // whose result counts, when done
  std::string finished_at;                  // when done: when its result was stored
  // The latest attempt that ended without a result (lost, abandoned or a failure kind).
  std::optional<AttemptRecord> last_failure;
  // Attempts up to this one came before `dca-master run --retry-failed` gave the job new ones:
  // neither their failures nor their losses count any more.
  int retried_after = 0;
  std::vector<JobLoss> losses;      // since then, oldest first
  int leases_after_first_loss = 0;  // ended leases after losses[0], cancelled ones aside
};

// The run's leases and the deaths of the workers that held them, what the poison rule weighs a
// job's losses against: every ended lease (cancelled ones aside) and those lost to a death;
// the same for re-leases (leases of jobs lost before), with those lost in each death; and how
// many jobs were ever lost.
struct LeaseLosses {
  int64_t leases = 0, lost = 0;
  int64_t re_leases = 0, re_lost = 0;
  std::map<std::string, int64_t> re_lost_by_death;
  int64_t jobs_lost = 0;
};

// Which jobs LoadJobs returns; an empty field matches everything.
struct JobFilter {
  std::optional<int64_t> test;
  std::optional<int> opponent;
  std::optional<std::string> state;   // queued, done or failed
  std::optional<std::string> worker;  // the worker whose result counts
  // A page of them: skip the first `offset` matching jobs, return at most `limit`.
  int64_t offset = 0;
  std::optional<int64_t> limit;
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
  // Workers that said how many games they run at once (wire `ready`).
  struct Offer {
    std::string worker;
    int slots = 0;
  };
  std::vector<Offer> offers;
  // Workers that said hello (their row in `workers` is made or its last_seen and host updated),
  // and workers put in quarantine.
  struct Seen {
    std::string worker;
    bool authenticated = false;
    std::string host;
  };
  std::vector<Seen> seen;
  struct Quarantine {
    std::string worker;
    std::string reason;
  };
  std::vector<Quarantine> quarantined;
  bool empty() const {
    return leased.empty() && ended.empty() && done.empty() && failed.empty() && seen.empty() &&
           quarantined.empty() && offers.empty();
  }
};

// One worker identity of the run, as the `workers` table keeps it.
struct WorkerRecord {
  std::string worker;          // its identity
  bool authenticated = false;  // named by its CURVE key's line in authorized_workers
  std::string host;            // of its latest hello
  std::string first_seen, last_seen;
  std::string quarantined_at;     // empty unless it was ever quarantined
  std::string quarantine_reason;  // why, for people: the failures' kind and detail
  std::string released_at;        // empty unless a user released it
  // Quarantined now: put in quarantine and not released since.
  bool quarantined() const { return !quarantined_at.empty() && released_at < quarantined_at; }
};

// Every done game of the run's tests with the worker whose result counts, what the outlier
// check of docs/protocol.md reads: workers by index into `workers`.
struct WorkerGames {
  struct Game {
    int64_t test = 0;
    int opponent = 0;
    int game = 0;
    int worker = 0;
    int goal_diff = 0;  // goals_for - goals_against
  };
  std::vector<std::string> workers;  // by name
  std::vector<Game> games;
};

// One line of the run's event log.
struct StoredEvent {
  int64_t id = 0;
  std::string at;  // ISO-8601 UTC
  std::string level;
  std::string message;
};

// How many jobs there are in each state.
struct JobCounts {
  int64_t total = 0;
  int64_t done = 0;
  int64_t failed = 0;
  int64_t queued() const { return total - done - failed; }
};

// A worker's recent work, for `status`.
struct WorkerActivity {
  std::string worker;
  int64_t leases = 0;       // leases it took since the given time
  int64_t games = 0;        // games whose counted result it delivered since then
  int64_t games_total = 0;  // ... and over the whole run
  std::string last_leased_at;
};

// What the jobs of one test against one opponent come to (a row of the job_totals summary).
struct OutcomeTotals {
  int64_t test = 0;
  int opponent = 0;
  JobCounts jobs;
  // Of its done games: the outcomes, and the goal differences summed and summed squared.
  int64_t wins = 0, draws = 0, losses = 0;
  int64_t goal_diff_sum = 0, goal_diff_squares = 0;
  OpponentResult result() const {
    return OpponentResult::FromTotals(wins, draws, losses, goal_diff_sum, goal_diff_squares);
  }
};

// One worker over the whole run (the worker_totals summary and the failed attempts).
struct WorkerTotals {
  std::string worker;
  std::optional<int> slots;  // what it offered last; unknown in files older than schema 4
  int64_t leases = 0;
  int64_t games = 0;     // counted results
  int64_t failures = 0;  // leases that ended without a result, cancelled ones aside
  std::string first_leased_at;
  std::string last_leased_at;
  // The latest lease, result, failure it reported or slot offer: when the master last heard of
  // it in a way that reached the file (heartbeats do not).
  std::string last_seen;
};

// An attempt that ended without a result, and the game it was for.
struct FailedAttempt {
  AttemptRecord attempt;
  int64_t test = 0;
  int opponent = 0;
  int game = 0;
  std::string ended_at;
};

// One value of a stored row as SQLite holds it: NULL, INTEGER, REAL or TEXT.
using StoredValue = std::variant<std::monostate, int64_t, double, std::string>;

// Where the store's timestamps come from; the tests inject a fixed clock.
using StoreClock = std::function<std::chrono::system_clock::time_point()>;

// Timestamps are ISO-8601 UTC with milliseconds, "2019-07-02T08:15:30.125Z", so they sort as
// text. Parse accepts exactly that form and returns nullopt for anything else.
std::string FormatTimestamp(std::chrono::system_clock::time_point time);
std::optional<std::chrono::system_clock::time_point> ParseTimestamp(std::string_view text);

// FNV-1a 64 of `text` as 16 lowercase hex digits: the config_hash the store keeps next to the
// config text, so two runs can be compared without parsing their configs.
std::string Fnv1a64Hex(std::string_view text);

class RunStore {
 public:
  enum class Mode {
    // The master's mode: takes the run's lock (RunLock) first, creates the file and its schema
    // if missing, upgrades an older schema.
    kReadWrite,
    kReadOnly,  // queries: the file must exist and is never created or modified
    // A short write beside a running master (dca-master release): no lock, no schema change;
    // the file must exist and be of this schema version.
    kSideWrite,
  };

  // PRAGMA user_version. 2 added tests.stopped, 3 the lease tokens and counts of attempts and
  // the workers table, 4 the summaries the master keeps as it commits (job_totals,
  // worker_totals, recent_activity) and an index of the failed attempts, 5 jobs.retried_after
  // (dca-master run --retry-failed). A read-write open upgrades an older file; a read-only one
  // reads it as it is, scanning the jobs and attempts where a newer file has summaries.
  static constexpr int kSchemaVersion = 5;
  static constexpr uint32_t kApplicationId = 0x44434131;  // PRAGMA application_id, "DCA1"
  // How long the per-second activity of schema 4 is kept (recent_activity).
  static constexpr int kRecentMinutes = 15;

  // Whether `path` is a regular file whose header is that of a dca run database (SQLite with
  // dca's application_id). Reads its first 100 bytes and nothing else; never throws.
  static bool IsRunDatabase(const std::filesystem::path& path);

  // The tables of the schema, in the order docs/schema.md describes them.
  static const std::vector<std::string>& TableNames();
  // Those this file has: a file older than schema 3 has no workers table.
  std::vector<std::string> Tables() const;

  // What Open checks (PRAGMA quick_check) to refuse a damaged file before anything is read.
  enum class Check {
    kWholeFile,  // every page, once: what the master and the queries that read it all do
    // The tables `status` reads: meta, tests, constraints, workers and the summaries of schema 4, a
    // few pages however many games the run has. In an older file, whose status reads the jobs and
    // attempts, the whole file.
    kStatusTables,
  };

  // Opens (or, in kReadWrite, creates) the store at `path`. Throws StoreError, leaving the file
  // untouched, if it is not a dca database or was written by a newer schema version. Every
  // timestamp the store writes comes from `clock` (default: the system clock).
  // kReadWrite waits up to `lock_wait` for another master's lock (RunLock::Acquire) and throws
  // RunLockError when it stays taken.
  static RunStore Open(const std::filesystem::path& path, Mode mode, StoreClock clock = {},
                       std::chrono::milliseconds lock_wait = std::chrono::milliseconds(0),
                       Check check = Check::kWholeFile);

  RunStore(RunStore&&) noexcept;
  RunStore& operator=(RunStore&&) noexcept;
  RunStore(const RunStore&) = delete;
  RunStore& operator=(const RunStore&) = delete;
  // Closing a read-write store switches the file back to a rollback journal if no other
  // connection has it open, so a stopped run is one self-contained file that read-only opens
  // need no side files for (best effort, never throws).
  ~RunStore();

  const std::filesystem::path& path() const { return path_; }

  // SQLite's synchronous setting of this connection: "normal" (the default a read-write store
  // opens with: durable across a crash of the master) or "full" (also across power loss, an
  // fsync per commit). Set throws std::invalid_argument for anything else.
  void SetSynchronous(const std::string& mode);
  std::string Synchronous() const;
  Mode mode() const { return mode_; }
  // The file's schema version, which a read-only open leaves as it is.
  int schema_version() const { return schema_version_; }

  // The effective config saved by SaveConfig, if any.
  std::optional<nlohmann::json> StoredConfig() const;
  // Stores the config's JSON text and its hash. If a config is stored already, does nothing
  // when it is equal and throws StoreError naming the differing JSON paths when it is not:
  // a run is resumed only with the config it was started with.
  void SaveConfig(const nlohmann::json& effective);
  // A run given a larger budget on resume: in one transaction the stored config becomes
  // `effective`, info budget_history gains {"games": the budget it replaces, "tests": the tests
  // stored by then}, and a finished run is running again. The caller has checked that only
  // search.budget.games grew.
  void GrowBudget(const nlohmann::json& effective);

  // Inserts a test. Saving a test index again with identical content is a no-op (a resumed
  // search replays its tests); with different content it throws StoreError. A staged test
  // (non-empty `stopped` on either side) may be saved again at a later stage: more games
  // replace the row, fewer (a resumed search replaying an earlier stage) are a no-op; its
  // phase, assignment and note must stay the same.
  void SaveTest(const TestRecord& test);
  // Appends an induced constraint; its id is the order of saving.
  void SaveConstraint(const InducedConstraint& constraint);
  // Dynamic Nash weights as they came into force (info weights, by number), with the tests
  // re-scored under them (as SaveTest saves them), in one transaction: saving a number again
  // replaces it (a resumed search solves them again), the next one is appended, and any later
  // one throws std::logic_error.
  void SaveWeights(const WeightsRecord& weights, const std::vector<TestRecord>& rescored);
  std::vector<WeightsRecord> LoadWeights() const;  // by number; empty for other runs

  // "running" (from the start, and again when a master resumes the run), "stopped" (the master
  // stopped before the end: a signal, a time limit, a failure; one that was killed leaves
  // "running") or "finished"; anything else throws std::invalid_argument.
  void SetState(const std::string& state);
  // Free-form run information for `status` (e.g. "progress": the test being played, "broker":
  // the broker's counters), as JSON text under `key`. Not for keys the store itself uses.
  void PutInfo(const std::string& key, const nlohmann::json& value);
  std::optional<nlohmann::json> Info(const std::string& key) const;
  std::string State() const;
  // When the file was created, and when anything was last written to it (meta created_at and
  // updated_at): the master writes at least every few seconds while it plays games.
  std::string CreatedAt() const;
  std::string UpdatedAt() const;

  // Appends to the event log; `level` is free text such as "info", "warn", "error".
  void LogEvent(std::string_view level, std::string_view message);

  std::vector<TestRecord> LoadTests() const;               // ordered by test index
  std::vector<InducedConstraint> LoadConstraints() const;  // ordered by id (saving order)
  std::vector<StoredEvent> LoadEvents() const;             // ordered by id

  // What EnsureJobs does with a stored job of another design point or seed.
  enum class OnConflict {
    kRefuse,  // throws StoreError: the database belongs to a different run
    // The search's jobs: a conflicting job of a test not in `tests` yet is a speculative game
    // of a guess that turned out wrong (another design point became that test). It is parked,
    // its test set to minus its job id, and a new job is made. Other conflicts are refused.
    kParkGuesses,
    kLeaveOut,  // speculative jobs, guesses themselves: left out of the result
  };
  // Creates the jobs of a test that are not stored yet (a job is identified by test, opponent
  // and game index) and returns all of them, stored state included, in the given order.
  std::vector<JobRecord> EnsureJobs(const std::vector<MatchJob>& jobs,
                                    OnConflict on_conflict = OnConflict::kRefuse);
  // Jobs matching the filter, ordered by test, opponent and game, with their attempts.
  std::vector<JobRecord> LoadJobs(const JobFilter& filter) const;
  // The same jobs one at a time, in two statements whatever their number: for runs with
  // millions of games, where LoadJobs would hold them all in memory.
  void ForEachJob(const JobFilter& filter,
                  const std::function<void(const JobRecord&)>& visit) const;
  // The job with this id, if any.
  std::optional<JobRecord> LoadJob(int64_t id) const;
  void Commit(const JobWrites& writes);
  // Jobs in the given state, all tests.
  int64_t CountJobs(const std::string& state) const;
  // Jobs by state, of one test or (without `test`) of all of them.
  JobCounts CountJobsByState(std::optional<int64_t> test = std::nullopt) const;
  // The lowest and highest test that has jobs, if any has.
  std::optional<std::pair<int64_t, int64_t>> TestsWithJobs() const;
  // For each timestamp of `since`, the number of games finished at or after it, in one pass.
  // From schema 4 on the store counts games per second and keeps those counts for
  // kRecentMinutes, so a time must be a whole second (".000Z") within that many minutes of now.
  std::vector<int64_t> CountGamesFinishedSince(const std::vector<std::string>& since) const;
  // Attempts that ended without a result, by their result ("lost", "runner_error", ...).
  std::map<std::string, int64_t> CountFailedAttempts() const;
  // Workers that took a lease at or after `since` (as for CountGamesFinishedSince), by name.
  std::vector<WorkerActivity> WorkersActiveSince(const std::string& since) const;
  // Every worker of the run, by name.
  std::vector<WorkerTotals> LoadWorkerTotals() const;
  // The jobs of every (test, opponent), ordered by test and opponent; parked jobs under their
  // own negative test.
  std::vector<OutcomeTotals> LoadOutcomeTotals() const;
  // The `limit` latest attempts that ended without a result (cancelled ones aside), newest first.
  std::vector<FailedAttempt> LatestFailures(int limit) const;

  // Ends every lease still open (a master that was killed left it so) with `result` and
  // `detail`, counting against no job; returns how many there were.
  int64_t EndOpenLeases(const std::string& result, const std::string& detail);
  // Every lease still open.
  int64_t CountOpenLeases() const;
  // Gives every failed job new attempts: queued again, its attempts so far counting no more.
  // Returns how many there were.
  int64_t RetryFailedJobs();
  // The run's leases and deaths, from the attempts (LeaseLosses); deaths of earlier masters are
  // told apart by their worker and the time their leases ended.
  LeaseLosses LoadLeaseLosses() const;

  // The workers table, by identity; empty for a file older than schema 3.
  std::vector<WorkerRecord> LoadWorkers() const;
  // Takes `worker` out of quarantine (kSideWrite or kReadWrite); false if it is not in
  // quarantine, so there is nothing to release.
  bool ReleaseWorker(const std::string& worker);
  // Done games summed per (test, opponent, worker), ordered so; parked games left out.
  // Every done game of the run's tests (parked ones aside), by test, opponent and game.
  WorkerGames LoadWorkerGames() const;

  // Whether any lease or counted result carries this worker name.
  bool HasWorker(const std::string& name) const;
  // Every worker name in the attempts table, sorted.
  std::vector<std::string> WorkerNames() const;

  // Runs `reads` in one read transaction, so everything it reads comes from the same snapshot
  // of the file however much the master writes meanwhile (in WAL mode the writer does not wait
  // for it). Calls may nest; `reads` must not write.
  void ReadConsistently(const std::function<void()>& reads) const;

  // The raw rows of `table` (one of TableNames()) in primary key order: `header` gets the
  // column names once, `row` each row's values. For exports that keep every column exactly.
  void ReadTable(const std::string& table,
                 const std::function<void(const std::vector<std::string>&)>& header,
                 const std::function<void(const std::vector<StoredValue>&)>& row) const;

 private:
  RunStore(std::filesystem::path path, Mode mode, std::unique_ptr<RunLock> lock,
           std::unique_ptr<sqlite::Connection> db, int schema_version);

  // Throws StoreError unless in kReadWrite mode, naming what was attempted.
  void RequireWritable(const char* what) const;
  // SaveTest's checks and write, inside the caller's transaction.
  void WriteTest(const TestRecord& test);
  // PutInfo's write, inside the caller's transaction.
  void WriteInfo(const std::string& key, const nlohmann::json& value);

  std::filesystem::path path_;
  Mode mode_ = Mode::kReadOnly;
  std::unique_ptr<RunLock> lock_;  // kReadWrite; declared before db_ so that it outlives it
  std::unique_ptr<sqlite::Connection> db_;
  int schema_version_ = kSchemaVersion;  // of the file, which a read-only open leaves as it is
};

}  // namespace dca
