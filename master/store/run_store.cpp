#include "master/store/run_store.h"

#include <sqlite3.h>

#include <algorithm>
#include <array>
#include <bit>
#include <charconv>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <ctime>
#include <fstream>
#include <tuple>
#include <unordered_map>
#include <utility>

#include "master/store/run_lock.h"

namespace dca {
namespace sqlite {

// Every message names the file, so a user with several runs knows which one failed.
[[noreturn]] static void Throw(const std::filesystem::path& path, std::string_view what) {
  throw StoreError(path.string() + ": " + std::string(what));
}

// SQLite counts every allocation under a global mutex for sqlite3_memory_used(), which dca never
// asks for; Debian's build has no lookaside allocator either, so each statement the broker runs
// allocates and frees a few times, and that count was a tenth of the commit's instructions
// (docs/benchmarks.md). Off before SQLite's first use in the process; once SQLite is initialized
// (a program that used it before opening a store) the call is refused and changes nothing.
static void DisableMemoryStatistics() {
  static const int once = sqlite3_config(SQLITE_CONFIG_MEMSTATUS, 0);
  (void)once;
}

// One open database handle and the clock of the timestamps it writes. Not thread-safe; the
// store has a single user at a time.
class Connection {
 public:
  Connection(const std::filesystem::path& path, bool read_only, bool immutable, StoreClock clock)
      : path_(path), clock_(std::move(clock)) {
    // NOMUTEX: the connection has one user at a time (see above), so SQLite's per-connection
    // mutex, taken by every bind, step and reset, only cost time (the broker makes a few of
    // those calls per game; docs/benchmarks.md).
    int flags = (read_only ? SQLITE_OPEN_READONLY : SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE) |
                SQLITE_OPEN_NOMUTEX;
    std::string name = path.string();
    if (immutable) {
      flags |= SQLITE_OPEN_URI;
      name = ImmutableUri(path);
    }
    DisableMemoryStatistics();
    const int rc = sqlite3_open_v2(name.c_str(), &db_, flags, nullptr);
    if (rc != SQLITE_OK) {
      // Even a failed open may allocate a handle that carries the message.
      const std::string message = db_ != nullptr ? sqlite3_errmsg(db_) : sqlite3_errstr(rc);
      sqlite3_close_v2(db_);
      db_ = nullptr;
      Throw(path_, "cannot open: " + message);
    }
    sqlite3_extended_result_codes(db_, 1);
  }

  ~Connection() {
    for (auto& [sql, stmt] : prepared_) {
      sqlite3_finalize(stmt);
    }
    if (restore_rollback_journal_) {
      // Fails with SQLITE_BUSY while another connection (a query) has the file open; then the
      // file simply stays in WAL mode, which is just as valid. Do not wait long for that.
      sqlite3_busy_timeout(db_, 100);
      sqlite3_exec(db_, "PRAGMA journal_mode=DELETE", nullptr, nullptr, nullptr);
    }
    sqlite3_close_v2(db_);
  }

  Connection(const Connection&) = delete;
  Connection& operator=(const Connection&) = delete;

  [[noreturn]] void Fail(std::string_view what) const {
    Throw(path_, std::string(what) + ": " + sqlite3_errmsg(db_));
  }

  void Exec(const char* sql) {
    if (sqlite3_exec(db_, sql, nullptr, nullptr, nullptr) != SQLITE_OK) {
      Fail(sql);
    }
  }

  // The statement for `sql`, prepared the first time and kept until the connection closes: the
  // broker commits a batch of games many times a second, and parsing its few statements cost
  // more than running them (bench/throughput, docs/benchmarks.md). Callers reset it after use.
  sqlite3_stmt* Prepared(const char* sql) {
    auto it = prepared_.find(sql);
    if (it != prepared_.end()) {
      return it->second;
    }
    sqlite3_stmt* stmt = nullptr;
    if (sqlite3_prepare_v3(db_, sql, -1, SQLITE_PREPARE_PERSISTENT, &stmt, nullptr) != SQLITE_OK) {
      Fail(std::string("cannot prepare '") + sql + "'");
    }
    prepared_.emplace(sql, stmt);
    return stmt;
  }
  // Runs a statement without rows from the cache (BEGIN IMMEDIATE, COMMIT).
  void ExecPrepared(const char* sql) {
    sqlite3_stmt* stmt = Prepared(sql);
    const int rc = sqlite3_step(stmt);
    sqlite3_reset(stmt);
    if (rc != SQLITE_DONE) {
      Fail(sql);
    }
  }

  sqlite3* handle() const { return db_; }
  const std::filesystem::path& path() const { return path_; }

  // Where the attempts rows of the leases this connection inserted are: job -> (attempt, rowid).
  // Ending a lease then updates its row by rowid instead of through the (job, attempt) index;
  // the update checks job and attempt, and falls back to the index when the row is not there.
  struct LeaseRow {
    int attempt = 0;
    int64_t rowid = 0;
  };
  std::unordered_map<int64_t, LeaseRow>& lease_rows() { return lease_rows_; }
  void RestoreRollbackJournalOnClose() { restore_rollback_journal_ = true; }
  // The timestamp to write now.
  std::string Now() const {
    return FormatTimestamp(clock_ ? clock_() : std::chrono::system_clock::now());
  }

 private:
  // "file:/dir/run.db?immutable=1" with everything but unreserved characters percent-encoded,
  // so '?', '#' and '%' in a path cannot be mistaken for URI syntax.
  static std::string ImmutableUri(const std::filesystem::path& path) {
    std::string uri = "file:";
    for (unsigned char c : std::filesystem::absolute(path).string()) {
      const bool plain = (c >= 'A' && c <= 'Z') || (c >= 'a' && c <= 'z') ||
                         (c >= '0' && c <= '9') || c == '/' || c == '.' || c == '-' || c == '_' ||
                         c == '~';
      if (plain) {
        uri += static_cast<char>(c);
      } else {
        char hex[4];
        std::snprintf(hex, sizeof hex, "%%%02X", c);
        uri += hex;
      }
    }
    return uri + "?immutable=1";
  }

  std::filesystem::path path_;
  StoreClock clock_;
  sqlite3* db_ = nullptr;
  bool restore_rollback_journal_ = false;
  std::map<std::string, sqlite3_stmt*, std::less<>> prepared_;
  std::unordered_map<int64_t, LeaseRow> lease_rows_;
};

// Asks Statement for the connection's cached copy of a statement (Connection::Prepared).
struct Cached {};

// One prepared statement. Bind parameters are 1-based, columns 0-based, as in SQLite.
class Statement {
 public:
  Statement(Connection& connection, const char* sql) : connection_(connection), sql_(sql) {
    if (sqlite3_prepare_v2(connection_.handle(), sql, -1, &stmt_, nullptr) != SQLITE_OK) {
      connection_.Fail(std::string("cannot prepare '") + sql + "'");
    }
  }
  // The connection's cached statement for `sql`: reset, not finalized, at the end. Errors name
  // the statement as `shown` when given (a statement of many rows by the one row it repeats).
  Statement(Connection& connection, const char* sql, Cached, const char* shown = nullptr)
      : connection_(connection),
        sql_(shown != nullptr ? shown : sql),
        stmt_(connection.Prepared(sql)),
        owned_(false) {}
  ~Statement() {
    if (owned_) {
      sqlite3_finalize(stmt_);
    } else {
      sqlite3_reset(stmt_);
      sqlite3_clear_bindings(stmt_);
    }
  }
  Statement(const Statement&) = delete;
  Statement& operator=(const Statement&) = delete;

  Statement& Bind(int index, int64_t value) {
    Check(sqlite3_bind_int64(stmt_, index, value));
    return *this;
  }
  Statement& Bind(int index, int value) { return Bind(index, static_cast<int64_t>(value)); }
  // SQLite stores NaN as NULL, which would come back as something else; callers reject NaN.
  Statement& Bind(int index, double value) {
    Check(sqlite3_bind_double(stmt_, index, value));
    return *this;
  }
  Statement& Bind(int index, const std::optional<double>& value) {
    Check(value ? sqlite3_bind_double(stmt_, index, *value) : sqlite3_bind_null(stmt_, index));
    return *this;
  }
  Statement& Bind(int index, std::string_view value) {
    Check(sqlite3_bind_text64(stmt_, index, value.data(), value.size(), SQLITE_TRANSIENT,
                              SQLITE_UTF8));
    return *this;
  }
  // Binds the text without copying it: `value` must outlive every Step until the statement is
  // reset and bound again (the broker's commit binds the fields of the writes it runs).
  Statement& BindStatic(int index, std::string_view value) {
    Check(
        sqlite3_bind_text64(stmt_, index, value.data(), value.size(), SQLITE_STATIC, SQLITE_UTF8));
    return *this;
  }
  Statement& Bind(int index, const char* value) { return Bind(index, std::string_view(value)); }
  Statement& Bind(int index, const std::string& value) {
    return Bind(index, std::string_view(value));
  }

  // Returns true with a row to read, false when the statement is done.
  bool Step() {
    const int rc = sqlite3_step(stmt_);
    if (rc == SQLITE_ROW) {
      return true;
    }
    if (rc == SQLITE_DONE) {
      return false;
    }
    connection_.Fail("'" + std::string(sql_) + "' failed");
  }
  // Runs a statement that returns no rows.
  void Run() {
    while (Step()) {
    }
  }
  // Makes the statement ready to run again with new bindings.
  void Reset() {
    sqlite3_reset(stmt_);
    sqlite3_clear_bindings(stmt_);
  }
  // Makes the statement ready to run again, keeping its bindings (and the memory of its text
  // parameters) for a caller that binds every parameter again: clearing them only to bind them
  // again freed and allocated that memory for every row.
  void Rewind() { sqlite3_reset(stmt_); }

  bool IsNull(int column) const { return sqlite3_column_type(stmt_, column) == SQLITE_NULL; }
  sqlite3_stmt* handle() const { return stmt_; }
  int64_t Int(int column) const { return sqlite3_column_int64(stmt_, column); }
  double Real(int column) const { return sqlite3_column_double(stmt_, column); }
  std::optional<double> OptionalReal(int column) const {
    if (IsNull(column)) {
      return std::nullopt;
    }
    return Real(column);
  }
  std::string Text(int column) const {
    const auto* text = reinterpret_cast<const char*>(sqlite3_column_text(stmt_, column));
    if (text == nullptr) {
      return {};
    }
    return std::string(text, static_cast<size_t>(sqlite3_column_bytes(stmt_, column)));
  }

 private:
  void Check(int rc) {
    if (rc != SQLITE_OK) {
      connection_.Fail("cannot bind a parameter of '" + std::string(sql_) + "'");
    }
  }

  Connection& connection_;
  const char* sql_;
  sqlite3_stmt* stmt_ = nullptr;
  bool owned_ = true;
};

// BEGIN IMMEDIATE takes the write lock up front, so a transaction that reads before it writes
// cannot fail half-way with SQLITE_BUSY; busy_timeout makes it wait for the lock instead.
// Rolls back unless Commit() is reached.
class Transaction {
 public:
  explicit Transaction(Connection& connection) : connection_(connection) {
    connection_.ExecPrepared("BEGIN IMMEDIATE");
  }
  ~Transaction() {
    if (!committed_) {
      sqlite3_exec(connection_.handle(), "ROLLBACK", nullptr, nullptr, nullptr);
    }
  }
  Transaction(const Transaction&) = delete;
  Transaction& operator=(const Transaction&) = delete;

  void Commit() {
    connection_.ExecPrepared("COMMIT");
    committed_ = true;
  }

 private:
  Connection& connection_;
  bool committed_ = false;
};

static int64_t PragmaInt(Connection& connection, const char* pragma) {
  Statement statement(connection, pragma);
  if (!statement.Step()) {
    connection.Fail(std::string("'") + pragma + "' returned nothing");
  }
  return statement.Int(0);
}

// Refuses a damaged file before anything is written to it: a master writing into it would
// spread the damage, and a query would print wrong numbers. quick_check reads every page but
// skips the index-content checks of integrity_check, so it costs one read of the file.
// `tables` empty: the whole file; else only those tables and their indexes.
static void RefuseIfCorrupt(Connection& connection, const std::vector<std::string>& tables) {
  std::string problems;
  try {
    std::vector<std::string> checks;
    for (const std::string& table : tables) {
      checks.push_back("PRAGMA quick_check(" + table + ")");
    }
    if (checks.empty()) {
      checks.push_back("PRAGMA quick_check(5)");
    }
    for (const std::string& sql : checks) {
      Statement check(connection, sql.c_str());
      while (check.Step()) {
        if (const std::string line = check.Text(0); line != "ok") {
          problems += "\n  " + line;
        }
      }
    }
  } catch (const StoreError& e) {
    const int code = sqlite3_errcode(connection.handle()) & 0xff;
    if (code != SQLITE_CORRUPT && code != SQLITE_NOTADB) {
      throw;  // busy, out of memory, unreadable: not a verdict on the file
    }
    problems = std::string("\n  ") + e.what();
  }
  if (!problems.empty()) {
    Throw(connection.path(),
          "is corrupt (SQLite's quick_check failed); nothing was written to it. Restore a copy "
          "or start a new --db:" +
              problems);
  }
}

}  // namespace sqlite

namespace {

using sqlite::Connection;
using sqlite::Statement;
using sqlite::Transaction;

constexpr int kBusyTimeoutMs = 5000;

// The tables of version 3 (with kCreateWorkers; version 1 lacked tests.stopped, 2 the lease
// tokens and the workers); UpgradeSchema brings a new file on to the current version like any
// older one. docs/schema.md explains every column.
constexpr int kCreatedVersion = 3;
// The first version with the summaries (job_totals, worker_outcomes, worker_totals,
// recent_activity), which the queries read instead of scanning the jobs and attempts.
constexpr int kSummariesVersion = 4;
constexpr const char* kCreateSchema = R"sql(
CREATE TABLE meta (
  key TEXT PRIMARY KEY,
  value TEXT NOT NULL
);
CREATE TABLE tests (
  test INTEGER PRIMARY KEY,
  phase INTEGER NOT NULL,
  assignment TEXT NOT NULL,
  games INTEGER NOT NULL,
  goal_diff REAL NOT NULL,
  std_error REAL NOT NULL,
  points REAL NOT NULL,
  temperature REAL,
  acceptance REAL,
  mark TEXT NOT NULL,
  note TEXT NOT NULL,
  recorded_at TEXT NOT NULL,
  stopped TEXT NOT NULL DEFAULT ''
);
CREATE TABLE constraints (
  id INTEGER PRIMARY KEY,
  before INTEGER NOT NULL,
  after INTEGER NOT NULL,
  test_better INTEGER NOT NULL,
  test_worse INTEGER NOT NULL,
  difference REAL NOT NULL,
  threshold REAL NOT NULL,
  added INTEGER NOT NULL
);
CREATE TABLE jobs (
  job INTEGER PRIMARY KEY,
  test INTEGER NOT NULL,
  opponent INTEGER NOT NULL,
  game INTEGER NOT NULL,
  seed INTEGER NOT NULL,
  side TEXT NOT NULL,
  assignment TEXT NOT NULL,
  state TEXT NOT NULL,
  worker TEXT,
  attempt INTEGER,
  goals_for INTEGER,
  goals_against INTEGER,
  duration_s REAL,
  finished_at TEXT,
  UNIQUE (test, opponent, game)
);
CREATE TABLE attempts (
  job INTEGER NOT NULL,
  attempt INTEGER NOT NULL,
  worker TEXT NOT NULL,
  leased_at TEXT NOT NULL,
  ended_at TEXT,
  result TEXT,
  detail TEXT,
  lease TEXT,
  counts INTEGER,
  PRIMARY KEY (job, attempt)
);
CREATE TABLE events (
  id INTEGER PRIMARY KEY,
  at TEXT NOT NULL,
  level TEXT NOT NULL,
  message TEXT NOT NULL
);
)sql";

// Version 3's table, made by a new file's schema and by the upgrade alike.
constexpr char kCreateWorkers[] = R"sql(CREATE TABLE workers (
  worker TEXT PRIMARY KEY,
  authenticated INTEGER NOT NULL,
  host TEXT NOT NULL,
  first_seen TEXT NOT NULL,
  last_seen TEXT NOT NULL,
  quarantined_at TEXT,
  quarantine_reason TEXT,
  released_at TEXT
))sql";

uint32_t BigEndian32(const unsigned char* bytes) {
  return (uint32_t{bytes[0]} << 24) | (uint32_t{bytes[1]} << 16) | (uint32_t{bytes[2]} << 8) |
         uint32_t{bytes[3]};
}

// What the file is before SQLite touches it. Reading the header ourselves means a file that
// is not ours is refused without SQLite ever opening it, so nothing (no -wal or -shm file, no
// hot-journal rollback, no checkpoint) can change it.
struct FileHeader {
  bool exists = false;
  bool empty = true;  // no file, or a zero-byte one (SQLite treats it as a new database)
  bool wal = false;   // file format 2: the file was last opened in WAL mode
};

FileHeader InspectFile(const std::filesystem::path& path) {
  FileHeader header;
  std::error_code error;
  const auto status = std::filesystem::status(path, error);
  if (!std::filesystem::exists(status)) {
    return header;
  }
  header.exists = true;
  if (!std::filesystem::is_regular_file(status)) {
    sqlite::Throw(path, "not a dca database (not a regular file)");
  }
  std::ifstream in(path, std::ios::binary);
  if (!in) {
    sqlite::Throw(path, "cannot read the file");
  }
  std::array<unsigned char, 100> bytes{};
  in.read(reinterpret_cast<char*>(bytes.data()), bytes.size());
  const auto length = in.gcount();
  if (length == 0) {
    return header;
  }
  header.empty = false;
  static constexpr char kMagic[] = "SQLite format 3";  // 16 bytes with its terminating NUL
  if (length < static_cast<std::streamsize>(bytes.size()) ||
      !std::equal(kMagic, kMagic + sizeof kMagic, bytes.begin())) {
    sqlite::Throw(path, "not a dca database (not an SQLite file)");
  }
  const uint32_t application_id = BigEndian32(&bytes[68]);
  if (application_id != RunStore::kApplicationId) {
    char hex[16];
    std::snprintf(hex, sizeof hex, "0x%08X", application_id);
    sqlite::Throw(path, std::string("not a dca database (an SQLite file with application_id ") +
                            hex + ", dca uses 0x44434131)");
  }
  header.wal = bytes[18] == 2 && bytes[19] == 2;
  return header;
}

bool SideFileExists(const std::filesystem::path& path, const char* suffix) {
  std::error_code error;
  return std::filesystem::exists(path.string() + suffix, error);
}

// Creates the schema unless a concurrent creator got there first. Runs in the rollback
// journal mode a new connection starts in, so the application_id reaches the main file at
// once and InspectFile can recognise the file from its first commit on.
void CreateSchemaIfMissing(Connection& db) {
  Transaction transaction(db);
  if (sqlite::PragmaInt(db, "PRAGMA user_version") != 0) {
    return;
  }
  db.Exec(kCreateSchema);
  db.Exec(kCreateWorkers);
  const std::string now = db.Now();
  Statement insert(db, "INSERT INTO meta(key, value) VALUES (?1, ?2)");
  for (const auto& [key, value] : {std::pair<const char*, std::string>{"state", "running"},
                                   {"created_at", now},
                                   {"updated_at", now}}) {
    insert.Bind(1, key).Bind(2, value).Run();
    insert.Reset();
  }
  db.Exec(("PRAGMA application_id = " + std::to_string(RunStore::kApplicationId)).c_str());
  db.Exec(("PRAGMA user_version = " + std::to_string(kCreatedVersion)).c_str());
  transaction.Commit();
}

// Version 3: the lease token of every attempt and whether it counts against its job (derived
// for the attempts before, by the rule of version 2), and the workers table.
void UpgradeToVersion3(Connection& db) {
  db.Exec("ALTER TABLE attempts ADD COLUMN lease TEXT");
  db.Exec("ALTER TABLE attempts ADD COLUMN counts INTEGER");
  db.Exec(
      "UPDATE attempts SET counts = (result NOT IN ('ok', 'abandoned', 'cancelled')) "
      "WHERE result IS NOT NULL");
  db.Exec(kCreateWorkers);
}

// Version 4: summaries of the jobs and attempts, kept by the master in the transactions that
// change those (SummaryChanges), so that `status` and `serve` read a number of rows that does
// not grow with the games. docs/schema.md explains every column.
constexpr const char* kCreateSummaries = R"sql(
CREATE TABLE job_totals (
  test INTEGER NOT NULL,
  opponent INTEGER NOT NULL,
  jobs INTEGER NOT NULL,
  done INTEGER NOT NULL,
  failed INTEGER NOT NULL,
  wins INTEGER NOT NULL,
  draws INTEGER NOT NULL,
  losses INTEGER NOT NULL,
  goal_diff_sum INTEGER NOT NULL,
  goal_diff_squares INTEGER NOT NULL,
  PRIMARY KEY (test, opponent)
) WITHOUT ROWID;
CREATE TABLE worker_outcomes (
  test INTEGER NOT NULL,
  opponent INTEGER NOT NULL,
  worker TEXT NOT NULL,
  games INTEGER NOT NULL,
  goal_diff_sum INTEGER NOT NULL,
  goal_diff_squares INTEGER NOT NULL,
  PRIMARY KEY (test, opponent, worker)
) WITHOUT ROWID;
CREATE TABLE worker_totals (
  worker TEXT PRIMARY KEY,
  slots INTEGER,
  leases INTEGER NOT NULL,
  games INTEGER NOT NULL,
  first_leased_at TEXT,
  last_leased_at TEXT,
  last_seen TEXT NOT NULL
) WITHOUT ROWID;
CREATE TABLE recent_activity (
  second TEXT NOT NULL,
  worker TEXT NOT NULL,
  leases INTEGER NOT NULL,
  games INTEGER NOT NULL,
  PRIMARY KEY (second, worker)
) WITHOUT ROWID;
CREATE INDEX attempts_unsuccessful ON attempts(ended_at, result, worker)
  WHERE result IS NOT NULL AND result <> 'ok';
)sql";

// The rows of job_totals computed from the jobs themselves: how version 4 fills the table for
// an older file, and what a read-only store of an older file reads instead of it.
constexpr const char* kOutcomeTotalsFromJobs =
    "SELECT test, opponent, COUNT(*), SUM(state = 'done'), SUM(state = 'failed'), "
    "SUM(state = 'done' AND goals_for > goals_against), "
    "SUM(state = 'done' AND goals_for = goals_against), "
    "SUM(state = 'done' AND goals_for < goals_against), "
    "SUM(CASE WHEN state = 'done' THEN goals_for - goals_against ELSE 0 END), "
    "SUM(CASE WHEN state = 'done' THEN (goals_for - goals_against) * (goals_for - goals_against) "
    "ELSE 0 END) FROM jobs GROUP BY test, opponent";

// Likewise for worker_outcomes: the done games per (test, opponent, worker), parked ones aside,
// which the outlier check reads (SumGamesByWorker).
constexpr const char* kWorkerOutcomesFromJobs =
    "SELECT test, opponent, worker, COUNT(*), SUM(goals_for - goals_against), "
    "SUM((goals_for - goals_against) * (goals_for - goals_against)) FROM jobs "
    "WHERE state = 'done' AND test >= 0 GROUP BY test, opponent, worker";

// Likewise for worker_totals (the slots a worker offered were not stored before version 4).
// A lease that was lost or cancelled was the master's doing, not a sign of its worker.
constexpr const char* kWorkerTotalsFromRows =
    "SELECT a.worker, NULL, a.leases, COALESCE(g.games, 0), a.first_leased_at, "
    "a.last_leased_at, MAX(a.last_seen, COALESCE(g.last_result, '')) FROM "
    "(SELECT worker, COUNT(*) AS leases, MIN(leased_at) AS first_leased_at, "
    "MAX(leased_at) AS last_leased_at, "
    "MAX(CASE WHEN result IS NULL OR result IN ('lost', 'cancelled') THEN leased_at "
    "ELSE ended_at END) AS last_seen FROM attempts GROUP BY worker) a "
    "LEFT JOIN (SELECT worker, COUNT(*) AS games, MAX(finished_at) AS last_result FROM jobs "
    "WHERE state = 'done' GROUP BY worker) g ON g.worker = a.worker";

// The second of a timestamp, "2019-07-02T08:15:30": the key of recent_activity.
std::string_view SecondOf(std::string_view timestamp) {
  return timestamp.substr(0, 19);
}

// recent_activity holds a minute more than the longest window read from it.
std::string RecentActivityCutoff(std::string_view now) {
  const auto time = ParseTimestamp(now);
  const auto cutoff = time.value_or(std::chrono::system_clock::time_point()) -
                      std::chrono::minutes(RunStore::kRecentMinutes + 1);
  return std::string(SecondOf(FormatTimestamp(cutoff)));
}

void UpgradeToVersion4(Connection& db) {
  db.Exec(kCreateSummaries);
  db.Exec((std::string("INSERT INTO job_totals ") + kOutcomeTotalsFromJobs).c_str());
  db.Exec((std::string("INSERT INTO worker_outcomes ") + kWorkerOutcomesFromJobs).c_str());
  db.Exec((std::string("INSERT INTO worker_totals ") + kWorkerTotalsFromRows).c_str());
  Statement recent(db,
                   "INSERT INTO recent_activity(second, worker, leases, games) "
                   "SELECT second, worker, SUM(leases), SUM(games) FROM ("
                   "SELECT substr(leased_at, 1, 19) AS second, worker, 1 AS leases, 0 AS games "
                   "FROM attempts WHERE leased_at >= ?1 UNION ALL "
                   "SELECT substr(finished_at, 1, 19), worker, 0, 1 FROM jobs "
                   "WHERE state = 'done' AND finished_at >= ?1) GROUP BY second, worker");
  recent.Bind(1, RecentActivityCutoff(db.Now())).Run();
}

// Brings a file of an older schema up to this one, in one transaction.
void UpgradeSchema(Connection& db) {
  Transaction transaction(db);
  const int64_t version = sqlite::PragmaInt(db, "PRAGMA user_version");
  if (version >= RunStore::kSchemaVersion) {
    return;
  }
  if (version < 2) {
    db.Exec("ALTER TABLE tests ADD COLUMN stopped TEXT NOT NULL DEFAULT ''");
  }
  if (version < 3) {
    UpgradeToVersion3(db);
  }
  if (version < 4) {
    UpgradeToVersion4(db);
  }
  db.Exec(("PRAGMA user_version = " + std::to_string(RunStore::kSchemaVersion)).c_str());
  transaction.Commit();
}

// Changes to the summaries within one transaction, added up and written at its end: a batch of
// games touches a few rows of them, so each row is written once per batch, not once per game.
class SummaryChanges {
 public:
  void AddJobs(int64_t test, int opponent, int64_t jobs) { jobs_[{test, opponent}].jobs += jobs; }
  // `sign` -1 takes a job's state out again (a parked job leaves its test).
  void AddDone(int64_t test, int opponent, const std::string& worker, int goals_for,
               int goals_against, int sign = 1) {
    JobDelta& d = jobs_[{test, opponent}];
    const int64_t diff = goals_for - goals_against;
    d.done += sign;
    (diff > 0 ? d.wins : diff == 0 ? d.draws : d.losses) += sign;
    d.goal_diff_sum += sign * diff;
    d.goal_diff_squares += sign * diff * diff;
    if (test >= 0) {  // parked games stay out of the outlier check
      OutcomeDelta& o = outcomes_[{test, opponent, worker}];
      o.games += sign;
      o.goal_diff_sum += sign * diff;
      o.goal_diff_squares += sign * diff * diff;
    }
  }
  void AddFailed(int64_t test, int opponent, int sign = 1) {
    jobs_[{test, opponent}].failed += sign;
  }
  void AddLease(const std::string& worker) {
    WorkerDelta& w = Worker(worker);
    ++w.leases;
    w.leased = true;
  }
  void AddGame(const std::string& worker) { ++Worker(worker).games; }
  void Seen(const std::string& worker) { Worker(worker); }
  void Offered(const std::string& worker, int slots) { Worker(worker).slots = slots; }

  void Write(Connection& db, const std::string& now) const {
    if (!jobs_.empty()) {
      Statement jobs(db,
                     "INSERT INTO job_totals(test, opponent, jobs, done, failed, wins, draws, "
                     "losses, goal_diff_sum, goal_diff_squares) "
                     "VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, ?9, ?10) "
                     "ON CONFLICT(test, opponent) DO UPDATE SET jobs = jobs + excluded.jobs, "
                     "done = done + excluded.done, failed = failed + excluded.failed, "
                     "wins = wins + excluded.wins, draws = draws + excluded.draws, "
                     "losses = losses + excluded.losses, "
                     "goal_diff_sum = goal_diff_sum + excluded.goal_diff_sum, "
                     "goal_diff_squares = goal_diff_squares + excluded.goal_diff_squares",
                     sqlite::Cached{});
      for (const auto& [key, d] : jobs_) {
        jobs.Bind(1, key.first)
            .Bind(2, key.second)
            .Bind(3, d.jobs)
            .Bind(4, d.done)
            .Bind(5, d.failed)
            .Bind(6, d.wins)
            .Bind(7, d.draws)
            .Bind(8, d.losses)
            .Bind(9, d.goal_diff_sum)
            .Bind(10, d.goal_diff_squares)
            .Run();
        jobs.Rewind();
      }
    }
    if (!outcomes_.empty()) {
      Statement outcomes(db,
                         "INSERT INTO worker_outcomes(test, opponent, worker, games, "
                         "goal_diff_sum, goal_diff_squares) VALUES (?1, ?2, ?3, ?4, ?5, ?6) "
                         "ON CONFLICT(test, opponent, worker) DO UPDATE SET "
                         "games = games + excluded.games, "
                         "goal_diff_sum = goal_diff_sum + excluded.goal_diff_sum, "
                         "goal_diff_squares = goal_diff_squares + excluded.goal_diff_squares",
                         sqlite::Cached{});
      for (const auto& [key, o] : outcomes_) {
        outcomes.Bind(1, std::get<0>(key))
            .Bind(2, std::get<1>(key))
            .BindStatic(3, std::get<2>(key))
            .Bind(4, o.games)
            .Bind(5, o.goal_diff_sum)
            .Bind(6, o.goal_diff_squares)
            .Run();
        outcomes.Rewind();
      }
    }
    if (workers_.empty()) {
      return;
    }
    Statement workers(db,
                      "INSERT INTO worker_totals(worker, slots, leases, games, first_leased_at, "
                      "last_leased_at, last_seen) VALUES (?1, ?2, ?3, ?4, ?5, ?5, ?6) "
                      "ON CONFLICT(worker) DO UPDATE SET slots = COALESCE(excluded.slots, slots), "
                      "leases = leases + excluded.leases, games = games + excluded.games, "
                      "first_leased_at = COALESCE(first_leased_at, excluded.first_leased_at), "
                      "last_leased_at = COALESCE(excluded.last_leased_at, last_leased_at), "
                      "last_seen = MAX(last_seen, excluded.last_seen)",
                      sqlite::Cached{});
    Statement recent(db,
                     "INSERT INTO recent_activity(second, worker, leases, games) "
                     "VALUES (?1, ?2, ?3, ?4) ON CONFLICT(second, worker) DO UPDATE SET "
                     "leases = leases + excluded.leases, games = games + excluded.games",
                     sqlite::Cached{});
    const std::string_view second = SecondOf(now);
    for (const auto& [worker, w] : workers_) {
      workers.BindStatic(1, worker);
      if (w.slots) {
        workers.Bind(2, *w.slots);
      } else {
        sqlite3_bind_null(workers.handle(), 2);
      }
      workers.Bind(3, w.leases).Bind(4, w.games);
      if (w.leased) {
        workers.BindStatic(5, now);
      } else {
        sqlite3_bind_null(workers.handle(), 5);
      }
      workers.BindStatic(6, now).Run();
      workers.Rewind();
      if (w.leases > 0 || w.games > 0) {
        recent.BindStatic(1, second).BindStatic(2, worker).Bind(3, w.leases).Bind(4, w.games).Run();
        recent.Rewind();
      }
    }
    Statement prune(db, "DELETE FROM recent_activity WHERE second < ?1", sqlite::Cached{});
    prune.Bind(1, RecentActivityCutoff(now)).Run();
  }

 private:
  struct JobDelta {
    int64_t jobs = 0, done = 0, failed = 0, wins = 0, draws = 0, losses = 0;
    int64_t goal_diff_sum = 0, goal_diff_squares = 0;
  };
  struct OutcomeDelta {
    int64_t games = 0, goal_diff_sum = 0, goal_diff_squares = 0;
  };
  struct WorkerDelta {
    int64_t leases = 0, games = 0;
    bool leased = false;
    std::optional<int> slots;
  };
  WorkerDelta& Worker(const std::string& name) { return workers_[name]; }

  std::map<std::pair<int64_t, int>, JobDelta> jobs_;
  std::map<std::tuple<int64_t, int, std::string>, OutcomeDelta> outcomes_;
  std::map<std::string, WorkerDelta> workers_;
};

std::optional<std::string> GetMeta(Connection& db, const char* key) {
  Statement select(db, "SELECT value FROM meta WHERE key = ?1");
  select.Bind(1, key);
  if (!select.Step()) {
    return std::nullopt;
  }
  return select.Text(0);
}

void PutMeta(Connection& db, const char* key, std::string_view value) {
  Statement upsert(db,
                   "INSERT INTO meta(key, value) VALUES (?1, ?2) "
                   "ON CONFLICT(key) DO UPDATE SET value = excluded.value",
                   sqlite::Cached{});
  upsert.Bind(1, key).Bind(2, value).Run();
}

void Touch(Connection& db) {
  PutMeta(db, "updated_at", db.Now());
}

void RejectNaN(const std::filesystem::path& path, const std::string& what, double value) {
  if (std::isnan(value)) {
    sqlite::Throw(path, what + " is NaN, which SQLite cannot store");
  }
}

DesignPoint ParseAssignment(const std::filesystem::path& path, int test, const std::string& text) {
  std::vector<Element> order;
  const char* begin = text.data();
  const char* const end = text.data() + text.size();
  while (begin != end) {
    if (*begin == ' ') {
      ++begin;
      continue;
    }
    Element element = 0;
    const auto [next, ec] = std::from_chars(begin, end, element);
    if (ec != std::errc() || (next != end && *next != ' ')) {
      sqlite::Throw(path, "test " + std::to_string(test) + ": malformed assignment '" + text + "'");
    }
    order.push_back(element);
    begin = next;
  }
  return DesignPoint(std::move(order));
}

// Version 1 of the schema had no `stopped`: its tests all played their full game count.
std::string SelectTests(int schema_version) {
  return std::string(
             "SELECT test, phase, assignment, games, goal_diff, std_error, points, "
             "temperature, acceptance, mark, note, ") +
         (schema_version >= 2 ? "stopped" : "''") + " FROM tests";
}

TestRecord ReadTest(const std::filesystem::path& path, const Statement& row) {
  TestRecord test;
  test.index = static_cast<int>(row.Int(0));
  test.phase = static_cast<int>(row.Int(1));
  test.design = ParseAssignment(path, test.index, row.Text(2));
  test.fitness.games = row.Int(3);
  test.fitness.goal_diff = row.Real(4);
  test.fitness.std_error = row.Real(5);
  test.fitness.points = row.Real(6);
  test.temperature = row.OptionalReal(7);
  test.acceptance = row.OptionalReal(8);
  test.mark = row.Text(9);
  test.note = row.Text(10);
  test.stopped = row.Text(11);
  return test;
}

// The fields in which two records of the same test differ, for the conflict message.
std::string DifferingFields(const TestRecord& a, const TestRecord& b) {
  std::string fields;
  auto check = [&fields](bool same, const char* name) {
    if (!same) {
      fields += fields.empty() ? "" : ", ";
      fields += name;
    }
  };
  check(a.phase == b.phase, "phase");
  check(a.design == b.design, "assignment");
  check(a.fitness.games == b.fitness.games, "games");
  check(a.fitness.goal_diff == b.fitness.goal_diff, "goal_diff");
  check(a.fitness.std_error == b.fitness.std_error, "std_error");
  check(a.fitness.points == b.fitness.points, "points");
  check(a.temperature == b.temperature, "temperature");
  check(a.acceptance == b.acceptance, "acceptance");
  check(a.mark == b.mark, "mark");
  check(a.note == b.note, "note");
  check(a.stopped == b.stopped, "stopped");
  return fields;
}

constexpr const char* kSelectJobs =
    "SELECT j.job, j.test, j.opponent, j.game, j.seed, j.side, j.assignment, j.state, j.worker, "
    "j.goals_for, j.goals_against, j.duration_s, j.finished_at FROM jobs j";

JobRecord ReadJob(const std::filesystem::path& path, const Statement& row) {
  JobRecord job;
  job.id = row.Int(0);
  job.match.test = row.Int(1);
  job.match.opponent = static_cast<int>(row.Int(2));
  job.match.game_index = static_cast<int>(row.Int(3));
  job.match.seed = static_cast<uint64_t>(row.Int(4));
  job.match.side = row.Text(5) == "right" ? Side::kRight : Side::kLeft;
  job.match.design = ParseAssignment(path, static_cast<int>(job.match.test), row.Text(6));
  job.state = row.Text(7);
  job.worker = row.Text(8);
  if (job.state == "done") {
    job.outcome =
        GameOutcome{static_cast<int>(row.Int(9)), static_cast<int>(row.Int(10)), row.Real(11)};
    job.finished_at = row.Text(12);
  }
  return job;
}

// The attempt columns AddAttempt reads, of the attempts table as `a`: job, attempt, worker,
// result, detail, lease, counts. A file before version 3 has no tokens, and its counts follow
// the rule it was written by.
std::string AttemptColumns(int schema_version) {
  return schema_version >= 3 ? "a.job, a.attempt, a.worker, a.result, a.detail, a.lease, a.counts"
                             : "a.job, a.attempt, a.worker, a.result, a.detail, NULL, "
                               "(a.result NOT IN ('ok', 'abandoned', 'cancelled'))";
}

// Adds one attempt row (AttemptColumns) to its job: the attempt count, the failures that count
// against it, who held each lease with which token, and the latest failure.
void AddAttempt(const Statement& row, JobRecord& job) {
  const int attempt = static_cast<int>(row.Int(1));
  job.leased_to[attempt] = row.Text(2);
  if (!row.IsNull(5)) {
    job.lease_tokens[attempt] = row.Text(5);
  }
  job.attempts = std::max(job.attempts, attempt);
  if (row.IsNull(3)) {
    return;  // still leased
  }
  const std::string result = row.Text(3);
  if (result == "ok" || result == "cancelled") {
    return;  // a cancelled speculative game was the master's choice, not the job's failure
  }
  const bool counts = !row.IsNull(6) && row.Int(6) != 0;
  job.failures += counts;
  if (!job.last_failure || job.last_failure->attempt < attempt) {
    job.last_failure = AttemptRecord{job.id, attempt, row.Text(2), result, row.Text(4), "", counts};
  }
}

std::string SelectAttemptsOfJob(int schema_version) {
  return "SELECT " + AttemptColumns(schema_version) +
         " FROM attempts a WHERE a.job = ?1 ORDER BY a.attempt";
}

// Fills the attempt fields of `job` with `select`, a prepared kSelectAttemptsOfJob.
void ReadAttempts(Statement& select, JobRecord& job) {
  select.Bind(1, job.id);
  while (select.Step()) {
    AddAttempt(select, job);
  }
  select.Reset();
}

// The WHERE clause of a job filter over "jobs j", with ?1..?4 for test, opponent, state and
// worker; built from fixed fragments so that SQLite can use the (test, opponent, game) index.
std::string JobFilterSql(const JobFilter& filter) {
  std::string where;
  auto add = [&where](bool present, const char* condition) {
    if (present) {
      where += where.empty() ? " WHERE " : " AND ";
      where += condition;
    }
  };
  add(filter.test.has_value(), "j.test = ?1");
  add(filter.opponent.has_value(), "j.opponent = ?2");
  add(filter.state.has_value(), "j.state = ?3");
  add(filter.worker.has_value(), "j.worker = ?4");
  return where;
}

void BindJobFilter(Statement& statement, const JobFilter& filter) {
  if (filter.test) {
    statement.Bind(1, *filter.test);
  }
  if (filter.opponent) {
    statement.Bind(2, *filter.opponent);
  }
  if (filter.state) {
    statement.Bind(3, *filter.state);
  }
  if (filter.worker) {
    statement.Bind(4, *filter.worker);
  }
  if (filter.limit) {
    statement.Bind(5, *filter.limit).Bind(6, filter.offset);
  }
}

// Ends a read transaction on destruction, also when the reads throw.
class ReadTransaction {
 public:
  explicit ReadTransaction(Connection& connection) : connection_(connection) {
    // In autocommit mode there is no transaction yet; inside one, the outer one is the
    // snapshot and this one does nothing.
    owner_ = sqlite3_get_autocommit(connection_.handle()) != 0;
    if (owner_) {
      connection_.Exec("BEGIN");
    }
  }
  ~ReadTransaction() {
    if (owner_) {
      sqlite3_exec(connection_.handle(), "COMMIT", nullptr, nullptr, nullptr);
    }
  }
  ReadTransaction(const ReadTransaction&) = delete;
  ReadTransaction& operator=(const ReadTransaction&) = delete;

 private:
  Connection& connection_;
  bool owner_ = false;
};

// DesignPoint::ToString's text ("2 3 5 4"), written without a stream: EnsureJobs makes one for
// every job of a test.
std::string AssignmentText(const DesignPoint& design) {
  std::string text;
  text.reserve(design.order().size() * 3);
  char digits[16];
  for (const Element e : design.order()) {
    if (!text.empty()) {
      text += ' ';
    }
    const auto [end, ec] = std::to_chars(digits, digits + sizeof digits, e);
    text.append(digits, end);
  }
  return text;
}

int64_t SingleInt(Statement& statement) {
  return statement.Step() ? statement.Int(0) : 0;
}

}  // namespace

std::string FormatTimestamp(std::chrono::system_clock::time_point time) {
  using std::chrono::floor;
  const auto millis = floor<std::chrono::milliseconds>(time);
  const auto days = floor<std::chrono::days>(millis);
  const std::chrono::year_month_day date(days);
  const std::chrono::hh_mm_ss clock(millis - days);
  char text[32];
  std::snprintf(
      text, sizeof text, "%04d-%02u-%02uT%02d:%02d:%02d.%03dZ", static_cast<int>(date.year()),
      static_cast<unsigned>(date.month()), static_cast<unsigned>(date.day()),
      static_cast<int>(clock.hours().count()), static_cast<int>(clock.minutes().count()),
      static_cast<int>(clock.seconds().count()), static_cast<int>(clock.subseconds().count()));
  return text;
}

std::optional<std::chrono::system_clock::time_point> ParseTimestamp(std::string_view text) {
  // "2019-07-02T08:15:30.125Z": digits at fixed places, these separators between them.
  static constexpr std::string_view kShape = "dddd-dd-ddTdd:dd:dd.dddZ";
  if (text.size() != kShape.size()) {
    return std::nullopt;
  }
  for (size_t i = 0; i < kShape.size(); ++i) {
    const bool digit = text[i] >= '0' && text[i] <= '9';
    if (kShape[i] == 'd' ? !digit : text[i] != kShape[i]) {
      return std::nullopt;
    }
  }
  auto number = [text](size_t at, size_t length) {
    int value = 0;
    for (size_t i = at; i < at + length; ++i) {
      value = value * 10 + (text[i] - '0');
    }
    return value;
  };
  const std::chrono::year_month_day date{std::chrono::year(number(0, 4)),
                                         std::chrono::month(static_cast<unsigned>(number(5, 2))),
                                         std::chrono::day(static_cast<unsigned>(number(8, 2)))};
  const int hours = number(11, 2), minutes = number(14, 2), seconds = number(17, 2);
  if (!date.ok() || hours > 23 || minutes > 59 || seconds > 59) {
    return std::nullopt;
  }
  return std::chrono::sys_days(date) + std::chrono::hours(hours) + std::chrono::minutes(minutes) +
         std::chrono::seconds(seconds) + std::chrono::milliseconds(number(20, 3));
}

std::string Fnv1a64Hex(std::string_view text) {
  uint64_t hash = 0xcbf29ce484222325ULL;  // FNV-1a 64 offset basis
  for (unsigned char c : text) {
    hash ^= c;
    hash *= 0x100000001b3ULL;  // FNV-1a 64 prime
  }
  char hex[17];
  std::snprintf(hex, sizeof hex, "%016llx", static_cast<unsigned long long>(hash));
  return hex;
}

RunStore::RunStore(std::filesystem::path path, Mode mode, std::unique_ptr<RunLock> lock,
                   std::unique_ptr<sqlite::Connection> db, int schema_version)
    : path_(std::move(path)),
      mode_(mode),
      lock_(std::move(lock)),
      db_(std::move(db)),
      schema_version_(schema_version) {}

RunStore::RunStore(RunStore&&) noexcept = default;
RunStore& RunStore::operator=(RunStore&&) noexcept = default;
RunStore::~RunStore() = default;

const std::vector<std::string>& RunStore::TableNames() {
  static const std::vector<std::string> kNames = {"meta",     "tests",  "constraints", "jobs",
                                                  "attempts", "events", "workers"};
  return kNames;
}

std::vector<std::string> RunStore::Tables() const {
  std::vector<std::string> tables = TableNames();
  if (schema_version_ < 3) {
    std::erase(tables, "workers");
  }
  return tables;
}

bool RunStore::IsRunDatabase(const std::filesystem::path& path) {
  try {
    return !InspectFile(path).empty;
  } catch (const StoreError&) {
    return false;  // not a regular file, unreadable, not SQLite, not dca's
  }
}

RunStore RunStore::Open(const std::filesystem::path& path, Mode mode, StoreClock clock,
                        std::chrono::milliseconds lock_wait, Check check) {
  const bool read_only = mode == Mode::kReadOnly;
  const bool existing_only = mode != Mode::kReadWrite;
  const FileHeader header = InspectFile(path);
  if (existing_only && !header.exists) {
    sqlite::Throw(path, "no such file (a query needs the database of an existing run)");
  }
  if (existing_only && header.empty) {
    sqlite::Throw(path, "not a dca database (the file is empty)");
  }
  // Before anything is written, and after the file was found to be a dca database (or none),
  // so a refused file gets no lock file beside it.
  std::unique_ptr<RunLock> lock;
  if (mode == Mode::kReadWrite) {
    lock = std::make_unique<RunLock>(RunLock::Acquire(path, lock_wait, [&](const std::string& who) {
      std::fprintf(stderr, "%s is in use by another master (%s); waiting up to %lld s for it\n",
                   path.c_str(), who.c_str(),
                   static_cast<long long>(
                       std::chrono::duration_cast<std::chrono::seconds>(lock_wait).count()));
    }));
  }
  // A WAL-mode file without its -wal and -shm files has no writer and nothing outside the
  // main file; a read-only connection would still create both, so open it immutable instead.
  const bool immutable =
      read_only && header.wal && !SideFileExists(path, "-wal") && !SideFileExists(path, "-shm");
  auto db = std::make_unique<Connection>(path, read_only, immutable, std::move(clock));
  if (sqlite3_busy_timeout(db->handle(), kBusyTimeoutMs) != SQLITE_OK) {
    db->Fail("cannot set busy_timeout");
  }
  if (!header.empty) {
    std::vector<std::string> tables;
    if (check == Check::kStatusTables &&
        sqlite::PragmaInt(*db, "PRAGMA user_version") >= kSummariesVersion) {
      tables = {"meta",       "tests",           "constraints",   "workers",
                "job_totals", "worker_outcomes", "worker_totals", "recent_activity"};
    }
    sqlite::RefuseIfCorrupt(*db, tables);
  }

  // The header on disk may be older than the one in the WAL; ask SQLite for the current one.
  const int64_t application_id = sqlite::PragmaInt(*db, "PRAGMA application_id");
  const int64_t version = sqlite::PragmaInt(*db, "PRAGMA user_version");
  if (!header.empty && application_id != kApplicationId) {
    sqlite::Throw(path, "not a dca database (application_id changed while opening)");
  }
  if (version > kSchemaVersion) {
    sqlite::Throw(path, "was written by a newer dca (schema " + std::to_string(version) +
                            ", this build reads up to " + std::to_string(kSchemaVersion) + ")");
  }
  if (read_only) {
    if (version < 1) {
      sqlite::Throw(path, "not a dca database (no schema)");
    }
    return RunStore(path, mode, nullptr, std::move(db), static_cast<int>(version));
  }
  if (mode == Mode::kSideWrite) {
    if (version != kSchemaVersion) {
      sqlite::Throw(path, "has schema version " + std::to_string(version) + ", not " +
                              std::to_string(kSchemaVersion) +
                              "; open it with this dca's dca-master run first (which upgrades it)");
    }
    return RunStore(path, mode, nullptr, std::move(db), kSchemaVersion);
  }

  CreateSchemaIfMissing(*db);
  UpgradeSchema(*db);
  // WAL lets queries read while the master writes; NORMAL is durable across a crash of the
  // process (the master's failure mode), and loses at most the last commits on power loss.
  {
    Statement journal(*db, "PRAGMA journal_mode=WAL");
    if (!journal.Step() || journal.Text(0) != "wal") {
      sqlite::Throw(path, "cannot switch to WAL journal mode");
    }
  }
  db->Exec("PRAGMA synchronous=NORMAL");
  db->RestoreRollbackJournalOnClose();
  return RunStore(path, mode, std::move(lock), std::move(db), kSchemaVersion);
}

void RunStore::SetSynchronous(const std::string& mode) {
  RequireWritable("set synchronous");
  if (mode != "normal" && mode != "full") {
    throw std::invalid_argument("synchronous: expected \"normal\" or \"full\", got \"" + mode +
                                "\"");
  }
  db_->Exec(mode == "full" ? "PRAGMA synchronous=FULL" : "PRAGMA synchronous=NORMAL");
}

std::string RunStore::Synchronous() const {
  switch (sqlite::PragmaInt(*db_, "PRAGMA synchronous")) {
    case 0:
      return "off";
    case 1:
      return "normal";
    case 2:
      return "full";
    default:
      return "extra";
  }
}

void RunStore::RequireWritable(const char* what) const {
  if (mode_ != Mode::kReadWrite) {
    sqlite::Throw(path_, std::string("cannot ") + what + ": the store is open read-only");
  }
}

std::optional<nlohmann::json> RunStore::StoredConfig() const {
  const std::optional<std::string> text = GetMeta(*db_, "config");
  if (!text) {
    return std::nullopt;
  }
  try {
    return nlohmann::json::parse(*text);
  } catch (const nlohmann::json::exception& e) {
    sqlite::Throw(path_, std::string("the stored config is not valid JSON: ") + e.what());
  }
}

void RunStore::SaveConfig(const nlohmann::json& effective) {
  RequireWritable("save the config");
  Transaction transaction(*db_);
  if (std::optional<nlohmann::json> stored = StoredConfig()) {
    if (*stored == effective) {
      return;
    }
    // A JSON patch from the stored config to the new one names every path that differs.
    std::string paths;
    for (const nlohmann::json& operation : nlohmann::json::diff(*stored, effective)) {
      paths += paths.empty() ? "" : ", ";
      paths += operation.at("path").get<std::string>();
    }
    sqlite::Throw(path_, "the config differs from the one this run was started with (at " + paths +
                             "); use a new database file for a new experiment");
  }
  const std::string text = effective.dump();
  PutMeta(*db_, "config", text);
  PutMeta(*db_, "config_hash", Fnv1a64Hex(text));
  Touch(*db_);
  transaction.Commit();
}

void RunStore::SaveTest(const TestRecord& test) {
  RequireWritable("save a test");
  const std::string name = "test " + std::to_string(test.index);
  RejectNaN(path_, name + " goal_diff", test.fitness.goal_diff);
  RejectNaN(path_, name + " std_error", test.fitness.std_error);
  RejectNaN(path_, name + " points", test.fitness.points);
  RejectNaN(path_, name + " temperature", test.temperature.value_or(0.0));
  RejectNaN(path_, name + " acceptance", test.acceptance.value_or(0.0));

  Transaction transaction(*db_);
  {
    Statement select(*db_, (SelectTests(schema_version_) + " WHERE test = ?1").c_str());
    select.Bind(1, test.index);
    if (select.Step()) {
      const TestRecord stored = ReadTest(path_, select);
      const std::string differing = DifferingFields(stored, test);
      if (differing.empty()) {
        return;  // a replayed test: already stored as it is
      }
      const bool staged = !stored.stopped.empty() || !test.stopped.empty();
      const bool same_test =
          stored.phase == test.phase && stored.design == test.design && stored.note == test.note;
      if (!staged || !same_test) {
        sqlite::Throw(path_, name + " is stored already with a different " + differing);
      }
      if (test.fitness.games < stored.fitness.games) {
        return;  // a resumed search replaying an earlier stage of it
      }
    }
  }
  // A later stage of a staged test replaces its row (REPLACE keeps the primary key).
  Statement insert(*db_,
                   "INSERT OR REPLACE INTO tests(test, phase, assignment, games, goal_diff, "
                   "std_error, points, temperature, acceptance, mark, note, recorded_at, stopped) "
                   "VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, ?9, ?10, ?11, ?12, ?13)");
  const std::string now = db_->Now();
  insert.Bind(1, test.index)
      .Bind(2, test.phase)
      .Bind(3, test.design.ToString())
      .Bind(4, test.fitness.games)
      .Bind(5, test.fitness.goal_diff)
      .Bind(6, test.fitness.std_error)
      .Bind(7, test.fitness.points)
      .Bind(8, test.temperature)
      .Bind(9, test.acceptance)
      .Bind(10, test.mark)
      .Bind(11, test.note)
      .Bind(12, now)
      .Bind(13, test.stopped)
      .Run();
  PutMeta(*db_, "updated_at", now);
  transaction.Commit();
}

void RunStore::SaveConstraint(const InducedConstraint& constraint) {
  RequireWritable("save a constraint");
  RejectNaN(path_, "constraint difference", constraint.difference);
  RejectNaN(path_, "constraint threshold", constraint.threshold);
  Transaction transaction(*db_);
  Statement insert(*db_,
                   "INSERT INTO constraints(before, after, test_better, test_worse, difference, "
                   "threshold, added) VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7)");
  insert.Bind(1, constraint.constraint.before)
      .Bind(2, constraint.constraint.after)
      .Bind(3, constraint.test_better)
      .Bind(4, constraint.test_worse)
      .Bind(5, constraint.difference)
      .Bind(6, constraint.threshold)
      .Bind(7, constraint.added ? 1 : 0)
      .Run();
  Touch(*db_);
  transaction.Commit();
}

void RunStore::SetState(const std::string& state) {
  if (state != "running" && state != "stopped" && state != "finished") {
    throw std::invalid_argument("run state: expected 'running', 'stopped' or 'finished', got '" +
                                state + "'");
  }
  RequireWritable("set the state");
  Transaction transaction(*db_);
  PutMeta(*db_, "state", state);
  Touch(*db_);
  transaction.Commit();
}

void RunStore::PutInfo(const std::string& key, const nlohmann::json& value) {
  RequireWritable("save run information");
  const std::string name = "info." + key;
  Transaction transaction(*db_);
  PutMeta(*db_, name.c_str(), value.dump());
  Touch(*db_);
  transaction.Commit();
}

std::optional<nlohmann::json> RunStore::Info(const std::string& key) const {
  const std::string name = "info." + key;
  const std::optional<std::string> text = GetMeta(*db_, name.c_str());
  if (!text) {
    return std::nullopt;
  }
  return nlohmann::json::parse(*text, nullptr, false);
}

std::string RunStore::State() const {
  std::optional<std::string> state = GetMeta(*db_, "state");
  if (!state) {
    sqlite::Throw(path_, "meta has no state");
  }
  return *state;
}

std::string RunStore::CreatedAt() const {
  return GetMeta(*db_, "created_at").value_or("");
}

std::string RunStore::UpdatedAt() const {
  return GetMeta(*db_, "updated_at").value_or("");
}

void RunStore::LogEvent(std::string_view level, std::string_view message) {
  RequireWritable("log an event");
  Transaction transaction(*db_);
  Statement insert(*db_, "INSERT INTO events(at, level, message) VALUES (?1, ?2, ?3)");
  insert.Bind(1, db_->Now()).Bind(2, level).Bind(3, message).Run();
  transaction.Commit();
}

std::vector<TestRecord> RunStore::LoadTests() const {
  Statement select(*db_, (SelectTests(schema_version_) + " ORDER BY test").c_str());
  std::vector<TestRecord> tests;
  while (select.Step()) {
    tests.push_back(ReadTest(path_, select));
  }
  return tests;
}

std::vector<InducedConstraint> RunStore::LoadConstraints() const {
  Statement select(*db_,
                   "SELECT before, after, test_better, test_worse, difference, threshold, added "
                   "FROM constraints ORDER BY id");
  std::vector<InducedConstraint> constraints;
  while (select.Step()) {
    InducedConstraint constraint;
    constraint.constraint.before = static_cast<Element>(select.Int(0));
    constraint.constraint.after = static_cast<Element>(select.Int(1));
    constraint.test_better = static_cast<int>(select.Int(2));
    constraint.test_worse = static_cast<int>(select.Int(3));
    constraint.difference = select.Real(4);
    constraint.threshold = select.Real(5);
    constraint.added = select.Int(6) != 0;
    constraints.push_back(constraint);
  }
  return constraints;
}

std::vector<StoredEvent> RunStore::LoadEvents() const {
  Statement select(*db_, "SELECT id, at, level, message FROM events ORDER BY id");
  std::vector<StoredEvent> events;
  while (select.Step()) {
    events.push_back({select.Int(0), select.Text(1), select.Text(2), select.Text(3)});
  }
  return events;
}

std::vector<JobRecord> RunStore::EnsureJobs(const std::vector<MatchJob>& jobs,
                                            OnConflict on_conflict) {
  RequireWritable("create jobs");
  Transaction transaction(*db_);
  Statement test_stored(*db_, "SELECT 1 FROM tests WHERE test = ?1");
  Statement park(*db_, "UPDATE jobs SET test = -job WHERE job = ?1");
  Statement insert(*db_,
                   "INSERT OR IGNORE INTO jobs(test, opponent, game, seed, side, assignment, "
                   "state) VALUES (?1, ?2, ?3, ?4, ?5, ?6, 'queued')");
  Statement select(
      *db_, (std::string(kSelectJobs) + " WHERE j.test = ?1 AND j.opponent = ?2 AND j.game = ?3")
                .c_str());
  Statement attempts(*db_, SelectAttemptsOfJob(schema_version_).c_str());
  std::vector<JobRecord> records;
  records.reserve(jobs.size());
  SummaryChanges summaries;
  // A new job is exactly what was inserted and has no attempts yet, so there is nothing to
  // read back (a run's jobs are mostly new; reading each back doubled the cost).
  auto insert_new = [&](const MatchJob& job) {
    const std::string assignment = AssignmentText(job.design);
    insert.Bind(1, job.test)
        .Bind(2, job.opponent)
        .Bind(3, job.game_index)
        .Bind(4, static_cast<int64_t>(job.seed))
        .BindStatic(5, job.side == Side::kLeft ? "left" : "right")
        .BindStatic(6, assignment)
        .Run();
    insert.Rewind();
    if (sqlite3_changes(db_->handle()) != 1) {
      return false;
    }
    JobRecord record;
    record.id = sqlite3_last_insert_rowid(db_->handle());
    record.match = job;
    records.push_back(std::move(record));
    summaries.AddJobs(job.test, job.opponent, 1);
    return true;
  };
  for (const MatchJob& job : jobs) {
    if (insert_new(job)) {
      continue;
    }
    select.Bind(1, job.test).Bind(2, job.opponent).Bind(3, job.game_index);
    if (!select.Step()) {
      sqlite::Throw(path_, "job of test " + std::to_string(job.test) + " vanished");
    }
    JobRecord record = ReadJob(path_, select);
    select.Reset();
    if (record.match.design != job.design || record.match.seed != job.seed) {
      if (on_conflict == OnConflict::kLeaveOut) {
        continue;
      }
      test_stored.Bind(1, job.test);
      const bool stored = test_stored.Step();
      test_stored.Reset();
      if (stored || on_conflict == OnConflict::kRefuse) {
        sqlite::Throw(path_, "job " + std::to_string(record.id) + " of test " +
                                 std::to_string(job.test) +
                                 " is stored with another design point "
                                 "or seed; the database belongs to a different search");
      }
      park.Bind(1, record.id).Run();
      park.Reset();
      // The parked job takes what it counted for to its own (negative) test.
      for (const auto& [test, sign] : {std::pair{record.match.test, -1}, {-record.id, 1}}) {
        summaries.AddJobs(test, record.match.opponent, sign);
        if (record.outcome) {
          summaries.AddDone(test, record.match.opponent, record.worker, record.outcome->goals_for,
                            record.outcome->goals_against, sign);
        } else if (record.state == "failed") {
          summaries.AddFailed(test, record.match.opponent, sign);
        }
      }
      if (!insert_new(job)) {
        sqlite::Throw(path_, "job of test " + std::to_string(job.test) + " could not be made");
      }
      continue;
    }
    ReadAttempts(attempts, record);
    records.push_back(std::move(record));
  }
  summaries.Write(*db_, db_->Now());
  Touch(*db_);
  transaction.Commit();
  return records;
}

std::vector<JobRecord> RunStore::LoadJobs(const JobFilter& filter) const {
  std::vector<JobRecord> jobs;
  ForEachJob(filter, [&jobs](const JobRecord& job) { jobs.push_back(job); });
  return jobs;
}

void RunStore::ForEachJob(const JobFilter& filter,
                          const std::function<void(const JobRecord&)>& visit) const {
  // A merge join: the jobs, and the attempts of the same jobs in the same order, walked side by
  // side. Both follow the (test, opponent, game) index and the attempts' primary key, so
  // SQLite sorts nothing, and one snapshot keeps the two in step while the master writes.
  const std::string where = JobFilterSql(filter);
  const std::string order = " ORDER BY j.test, j.opponent, j.game";
  std::string jobs_sql = kSelectJobs + where + order;
  std::string attempts_sql = "SELECT " + AttemptColumns(schema_version_) +
                             " FROM jobs j JOIN attempts a ON a.job = j.job" + where + order +
                             ", a.attempt";
  if (filter.limit) {
    // A page: the attempts of exactly its jobs, from the same page of them.
    const std::string page = " LIMIT ?5 OFFSET ?6";
    attempts_sql = "SELECT " + AttemptColumns(schema_version_) +
                   " FROM (SELECT j.job, j.test, j.opponent, j.game FROM jobs j" + where + order +
                   page + ") j JOIN attempts a ON a.job = j.job" + order + ", a.attempt";
    jobs_sql += page;
  }
  ReadTransaction snapshot(*db_);
  Statement jobs(*db_, jobs_sql.c_str());
  Statement attempts(*db_, attempts_sql.c_str());
  BindJobFilter(jobs, filter);
  BindJobFilter(attempts, filter);
  bool attempt_row = attempts.Step();
  while (jobs.Step()) {
    JobRecord job = ReadJob(path_, jobs);
    while (attempt_row && attempts.Int(0) == job.id) {
      AddAttempt(attempts, job);
      attempt_row = attempts.Step();
    }
    visit(job);
  }
}

std::optional<JobRecord> RunStore::LoadJob(int64_t id) const {
  Statement select(*db_, (std::string(kSelectJobs) + " WHERE j.job = ?1").c_str());
  select.Bind(1, id);
  if (!select.Step()) {
    return std::nullopt;
  }
  JobRecord record = ReadJob(path_, select);
  Statement attempts(*db_, SelectAttemptsOfJob(schema_version_).c_str());
  ReadAttempts(attempts, record);
  return record;
}

namespace {

constexpr const char* kInsertLease =
    "INSERT INTO attempts(job, attempt, worker, leased_at, lease) VALUES (?1, ?2, ?3, ?4, ?5)";
constexpr int kMaxLeaseRows = 32;  // a power of two

// kInsertLease for `rows` rows at once (a power of two up to kMaxLeaseRows): one statement per
// row cost SQLite about as much again for starting and ending the statement as for the row.
const char* InsertLeasesSql(int rows) {
  static const std::array<std::string, 6> kSql = [] {
    std::array<std::string, 6> sql;
    for (size_t k = 0; k < sql.size(); ++k) {
      std::string text = "INSERT INTO attempts(job, attempt, worker, leased_at, lease) VALUES ";
      for (int row = 0; row < (1 << k); ++row) {
        text += row == 0 ? "(?, ?, ?, ?, ?)" : ", (?, ?, ?, ?, ?)";
      }
      sql[k] = std::move(text);
    }
    return sql;
  }();
  static_assert(kMaxLeaseRows == 1 << (kSql.size() - 1));
  return kSql[static_cast<size_t>(std::countr_zero(static_cast<unsigned>(rows)))].c_str();
}

}  // namespace

void RunStore::Commit(const JobWrites& writes) {
  RequireWritable("record games");
  if (writes.empty()) {
    return;
  }
  // One timestamp for the batch; the texts are bound without copies (they live in `writes` and
  // here until the statements are rewound) and each statement is rewound, not cleared, between
  // rows, since every row binds all its parameters.
  const std::string now = db_->Now();
  Transaction transaction(*db_);
  SummaryChanges summaries;
  for (const JobWrites::Offer& offer : writes.offers) {
    summaries.Offered(offer.worker, offer.slots);
  }
  auto& lease_rows = db_->lease_rows();
  if (lease_rows.size() > 100000) {
    lease_rows.clear();  // leases that never ended; the map only saves time, so forget them
  }
  // The leases in order, in statements of the largest power of two of rows that is left (the
  // rowids and rows are those of one statement per lease; a failure names kInsertLease).
  for (size_t first = 0; first < writes.leased.size();) {
    const int rows = static_cast<int>(
        std::bit_floor(std::min<size_t>(writes.leased.size() - first, kMaxLeaseRows)));
    Statement lease(*db_, InsertLeasesSql(rows), sqlite::Cached{}, kInsertLease);
    for (int row = 0; row < rows; ++row) {
      const AttemptRecord& a = writes.leased[first + static_cast<size_t>(row)];
      const int at = 5 * row;
      lease.Bind(at + 1, a.job)
          .Bind(at + 2, a.attempt)
          .BindStatic(at + 3, a.worker)
          .BindStatic(at + 4, now)
          .BindStatic(at + 5, a.lease);
    }
    lease.Run();
    // A statement's rows get consecutive rowids, each the largest so far plus one; should they
    // not (a table whose largest rowid is the largest possible), the checked update finds out.
    const int64_t last = sqlite3_last_insert_rowid(db_->handle());
    for (int row = 0; row < rows; ++row) {
      const AttemptRecord& a = writes.leased[first + static_cast<size_t>(row)];
      lease_rows[a.job] = {a.attempt, last - (rows - 1 - row)};
      summaries.AddLease(a.worker);
    }
    first += static_cast<size_t>(rows);
  }
  {
    constexpr const char* kEndAttempt =
        "UPDATE attempts SET ended_at = ?3, result = ?4, detail = ?5, counts = ?7 "
        "WHERE job = ?1 AND attempt = ?2";
    Statement end(*db_, kEndAttempt, sqlite::Cached{});
    Statement end_row(*db_,
                      "UPDATE attempts SET ended_at = ?3, result = ?4, detail = ?5, counts = ?7 "
                      "WHERE rowid = ?6 AND job = ?1 AND attempt = ?2",
                      sqlite::Cached{}, kEndAttempt);
    for (const AttemptRecord& a : writes.ended) {
      // A lost or cancelled lease is the master's doing; anything else the worker reported.
      if (!a.worker.empty() && a.result != "lost" && a.result != "cancelled") {
        summaries.Seen(a.worker);
      }
      if (auto row = lease_rows.find(a.job); row != lease_rows.end()) {
        const Connection::LeaseRow known = row->second;
        lease_rows.erase(row);
        if (known.attempt == a.attempt) {
          end_row.Bind(1, a.job)
              .Bind(2, a.attempt)
              .BindStatic(3, now)
              .BindStatic(4, a.result)
              .BindStatic(5, a.detail)
              .Bind(6, known.rowid)
              .Bind(7, a.counts ? 1 : 0)
              .Run();
          end_row.Rewind();
          if (sqlite3_changes(db_->handle()) == 1) {
            continue;
          }
        }
      }
      end.Bind(1, a.job)
          .Bind(2, a.attempt)
          .BindStatic(3, now)
          .BindStatic(4, a.result)
          .BindStatic(5, a.detail)
          .Bind(7, a.counts ? 1 : 0)
          .Run();
      end.Rewind();
    }
  }
  {
    // RETURNING says which test the game counts for, and nothing for a job that was done
    // already (a duplicate result), which then counts for nothing.
    Statement done(*db_,
                   "UPDATE jobs SET state = 'done', worker = ?2, attempt = ?3, goals_for = ?4, "
                   "goals_against = ?5, duration_s = ?6, finished_at = ?7 "
                   "WHERE job = ?1 AND state = 'queued' RETURNING test, opponent",
                   sqlite::Cached{});
    for (const JobWrites::Done& d : writes.done) {
      done.Bind(1, d.job)
          .BindStatic(2, d.worker)
          .Bind(3, d.attempt)
          .Bind(4, d.outcome.goals_for)
          .Bind(5, d.outcome.goals_against)
          .Bind(6, d.outcome.duration_s)
          .BindStatic(7, now);
      if (done.Step()) {
        summaries.AddDone(done.Int(0), static_cast<int>(done.Int(1)), d.worker, d.outcome.goals_for,
                          d.outcome.goals_against);
        summaries.AddGame(d.worker);
        done.Run();
      }
      done.Rewind();
    }
  }
  {
    Statement failed(*db_,
                     "UPDATE jobs SET state = 'failed' WHERE job = ?1 AND state = 'queued' "
                     "RETURNING test, opponent",
                     sqlite::Cached{});
    for (int64_t job : writes.failed) {
      failed.Bind(1, job);
      if (failed.Step()) {
        summaries.AddFailed(failed.Int(0), static_cast<int>(failed.Int(1)));
        failed.Run();
      }
      failed.Rewind();
    }
  }
  if (!writes.seen.empty()) {
    Statement seen(*db_,
                   "INSERT INTO workers(worker, authenticated, host, first_seen, last_seen) "
                   "VALUES (?1, ?2, ?3, ?4, ?4) ON CONFLICT(worker) DO UPDATE SET "
                   "authenticated = excluded.authenticated, host = excluded.host, "
                   "last_seen = excluded.last_seen",
                   sqlite::Cached{});
    for (const JobWrites::Seen& w : writes.seen) {
      seen.BindStatic(1, w.worker)
          .Bind(2, w.authenticated ? 1 : 0)
          .BindStatic(3, w.host)
          .BindStatic(4, now)
          .Run();
      seen.Rewind();
    }
  }
  if (!writes.quarantined.empty()) {
    Statement quarantine(
        *db_,
        "INSERT INTO workers(worker, authenticated, host, first_seen, last_seen, quarantined_at, "
        "quarantine_reason) VALUES (?1, 0, '', ?2, ?2, ?2, ?3) ON CONFLICT(worker) DO UPDATE SET "
        "quarantined_at = excluded.quarantined_at, quarantine_reason = excluded.quarantine_reason",
        sqlite::Cached{});
    for (const JobWrites::Quarantine& q : writes.quarantined) {
      quarantine.BindStatic(1, q.worker).BindStatic(2, now).BindStatic(3, q.reason).Run();
      quarantine.Rewind();
    }
  }
  summaries.Write(*db_, now);
  PutMeta(*db_, "updated_at", now);
  transaction.Commit();
}

int64_t RunStore::EndOpenLeases(const std::string& result, const std::string& detail) {
  RequireWritable("end open leases");
  Transaction transaction(*db_);
  Statement end(*db_,
                "UPDATE attempts SET ended_at = ?1, result = ?2, detail = ?3, counts = 0 "
                "WHERE ended_at IS NULL");
  end.Bind(1, db_->Now()).Bind(2, result).Bind(3, detail).Run();
  const int64_t ended = sqlite3_changes(db_->handle());
  db_->lease_rows().clear();
  if (ended > 0) {
    Touch(*db_);
  }
  transaction.Commit();
  return ended;
}

int64_t RunStore::CountOpenLeases() const {
  Statement count(*db_, "SELECT COUNT(*) FROM attempts WHERE ended_at IS NULL");
  return SingleInt(count);
}

std::vector<WorkerRecord> RunStore::LoadWorkers() const {
  std::vector<WorkerRecord> workers;
  if (schema_version_ < 3) {
    return workers;
  }
  Statement select(*db_,
                   "SELECT worker, authenticated, host, first_seen, last_seen, "
                   "IFNULL(quarantined_at, ''), IFNULL(quarantine_reason, ''), "
                   "IFNULL(released_at, '') FROM workers ORDER BY worker");
  while (select.Step()) {
    WorkerRecord w;
    w.worker = select.Text(0);
    w.authenticated = select.Int(1) != 0;
    w.host = select.Text(2);
    w.first_seen = select.Text(3);
    w.last_seen = select.Text(4);
    w.quarantined_at = select.Text(5);
    w.quarantine_reason = select.Text(6);
    w.released_at = select.Text(7);
    workers.push_back(std::move(w));
  }
  return workers;
}

bool RunStore::ReleaseWorker(const std::string& worker) {
  if (mode_ == Mode::kReadOnly) {
    sqlite::Throw(path_, "cannot release a worker: the store is open read-only");
  }
  Transaction transaction(*db_);
  Statement release(*db_,
                    "UPDATE workers SET released_at = ?2 WHERE worker = ?1 AND quarantined_at "
                    "IS NOT NULL AND (released_at IS NULL OR released_at < quarantined_at)");
  release.Bind(1, worker).Bind(2, db_->Now()).Run();
  const bool released = sqlite3_changes(db_->handle()) == 1;
  transaction.Commit();
  return released;
}

std::vector<WorkerGameSums> RunStore::SumGamesByWorker() const {
  const std::string sql =
      schema_version_ >= kSummariesVersion
          ? "SELECT test, opponent, worker, games, goal_diff_sum, goal_diff_squares FROM "
            "worker_outcomes WHERE games > 0 ORDER BY test, opponent, worker"
          : std::string(kWorkerOutcomesFromJobs) + " ORDER BY test, opponent, worker";
  Statement select(*db_, sql.c_str());
  std::vector<WorkerGameSums> sums;
  while (select.Step()) {
    sums.push_back({select.Int(0), static_cast<int>(select.Int(1)), select.Text(2), select.Int(3),
                    select.Real(4), select.Real(5)});
  }
  return sums;
}

int64_t RunStore::CountJobs(const std::string& state) const {
  Statement count(*db_, "SELECT COUNT(*) FROM jobs WHERE state = ?1");
  count.Bind(1, state);
  count.Step();
  return count.Int(0);
}

JobCounts RunStore::CountJobsByState(std::optional<int64_t> test) const {
  // TOTAL is 0.0 rather than NULL over no rows; counts fit a double exactly.
  const std::string sql =
      std::string(schema_version_ >= kSummariesVersion
                      ? "SELECT TOTAL(jobs), TOTAL(done), TOTAL(failed) FROM job_totals"
                      : "SELECT COUNT(*), TOTAL(state = 'done'), TOTAL(state = 'failed') "
                        "FROM jobs") +
      (test ? " WHERE test = ?1" : "");
  Statement count(*db_, sql.c_str());
  if (test) {
    count.Bind(1, *test);
  }
  JobCounts counts;
  if (count.Step()) {
    counts.total = count.Int(0);
    counts.done = count.Int(1);
    counts.failed = count.Int(2);
  }
  return counts;
}

std::optional<std::pair<int64_t, int64_t>> RunStore::TestsWithJobs() const {
  Statement range(*db_, schema_version_ >= kSummariesVersion
                            ? "SELECT MIN(test), MAX(test) FROM job_totals WHERE test >= 0 "
                              "AND jobs > 0"
                            : "SELECT MIN(test), MAX(test) FROM jobs WHERE test >= 0");
  if (!range.Step() || range.IsNull(0)) {
    return std::nullopt;
  }
  return std::make_pair(range.Int(0), range.Int(1));
}

std::vector<int64_t> RunStore::CountGamesFinishedSince(
    const std::vector<std::string>& since) const {
  if (since.empty()) {
    return {};
  }
  // Version 4 sums the games per second of recent_activity from the earliest time on.
  const bool recent = schema_version_ >= kSummariesVersion;
  std::string sql = "SELECT ";
  for (size_t i = 0; i < since.size(); ++i) {
    const std::string parameter = "?" + std::to_string(i + 1);
    sql += (i == 0 ? "" : ", ") + (recent ? "TOTAL(games * (second >= " + parameter + "))"
                                          : "TOTAL(finished_at >= " + parameter + ")");
  }
  const auto earliest = std::min_element(since.begin(), since.end());
  sql += recent ? " FROM recent_activity WHERE second >= ?" + std::to_string(since.size() + 1)
                : std::string(" FROM jobs WHERE state = 'done'");
  Statement count(*db_, sql.c_str());
  for (size_t i = 0; i < since.size(); ++i) {
    count.Bind(static_cast<int>(i + 1), recent ? SecondOf(since[i]) : std::string_view(since[i]));
  }
  if (recent) {
    count.Bind(static_cast<int>(since.size() + 1), SecondOf(*earliest));
  }
  std::vector<int64_t> counts(since.size(), 0);
  if (count.Step()) {
    for (size_t i = 0; i < since.size(); ++i) {
      counts[i] = count.Int(static_cast<int>(i));
    }
  }
  return counts;
}

std::map<std::string, int64_t> RunStore::CountFailedAttempts() const {
  Statement count(*db_,
                  "SELECT result, COUNT(*) FROM attempts "
                  "WHERE result IS NOT NULL AND result <> 'ok' GROUP BY result");
  std::map<std::string, int64_t> counts;
  while (count.Step()) {
    counts[count.Text(0)] = count.Int(1);
  }
  return counts;
}

std::vector<WorkerActivity> RunStore::WorkersActiveSince(const std::string& since) const {
  ReadTransaction snapshot(*db_);
  std::vector<WorkerActivity> workers;
  if (schema_version_ >= kSummariesVersion) {
    Statement recent(*db_,
                     "SELECT r.worker, SUM(r.leases), SUM(r.games), w.games, w.last_leased_at "
                     "FROM recent_activity r JOIN worker_totals w ON w.worker = r.worker "
                     "WHERE r.second >= ?1 GROUP BY r.worker HAVING SUM(r.leases) > 0 "
                     "ORDER BY r.worker");
    recent.Bind(1, SecondOf(since));
    while (recent.Step()) {
      workers.push_back(
          {recent.Text(0), recent.Int(1), recent.Int(2), recent.Int(3), recent.Text(4)});
    }
    return workers;
  }
  {
    Statement leases(*db_,
                     "SELECT worker, COUNT(*), MAX(leased_at) FROM attempts "
                     "WHERE leased_at >= ?1 GROUP BY worker ORDER BY worker");
    leases.Bind(1, since);
    while (leases.Step()) {
      WorkerActivity worker;
      worker.worker = leases.Text(0);
      worker.leases = leases.Int(1);
      worker.last_leased_at = leases.Text(2);
      workers.push_back(std::move(worker));
    }
  }
  if (workers.empty()) {
    return workers;
  }
  Statement games(*db_,
                  "SELECT worker, COUNT(*), TOTAL(finished_at >= ?1) FROM jobs "
                  "WHERE state = 'done' GROUP BY worker");
  games.Bind(1, since);
  while (games.Step()) {
    const std::string name = games.Text(0);
    const auto it = std::lower_bound(
        workers.begin(), workers.end(), name,
        [](const WorkerActivity& w, const std::string& n) { return w.worker < n; });
    if (it != workers.end() && it->worker == name) {
      it->games_total = games.Int(1);
      it->games = games.Int(2);
    }
  }
  return workers;
}

std::vector<WorkerTotals> RunStore::LoadWorkerTotals() const {
  ReadTransaction snapshot(*db_);
  std::vector<WorkerTotals> workers;
  {
    const std::string sql =
        schema_version_ >= kSummariesVersion
            ? "SELECT worker, slots, leases, games, first_leased_at, last_leased_at, last_seen "
              "FROM worker_totals ORDER BY worker"
            : std::string(kWorkerTotalsFromRows) + " ORDER BY a.worker";
    Statement select(*db_, sql.c_str());
    while (select.Step()) {
      WorkerTotals w;
      w.worker = select.Text(0);
      if (!select.IsNull(1)) {
        w.slots = static_cast<int>(select.Int(1));
      }
      w.leases = select.Int(2);
      w.games = select.Int(3);
      w.first_leased_at = select.Text(4);
      w.last_leased_at = select.Text(5);
      w.last_seen = select.Text(6);
      workers.push_back(std::move(w));
    }
  }
  // Failures are few, and the attempts_unsuccessful index holds just them (from version 4).
  Statement failures(*db_,
                     "SELECT worker, COUNT(*) FROM attempts WHERE result IS NOT NULL AND "
                     "result <> 'ok' AND result <> 'cancelled' GROUP BY worker");
  while (failures.Step()) {
    const std::string name = failures.Text(0);
    const auto it =
        std::lower_bound(workers.begin(), workers.end(), name,
                         [](const WorkerTotals& w, const std::string& n) { return w.worker < n; });
    if (it != workers.end() && it->worker == name) {
      it->failures = failures.Int(1);
    }
  }
  return workers;
}

std::vector<OutcomeTotals> RunStore::LoadOutcomeTotals() const {
  const std::string sql =
      schema_version_ >= kSummariesVersion
          ? "SELECT test, opponent, jobs, done, failed, wins, draws, losses, goal_diff_sum, "
            "goal_diff_squares FROM job_totals WHERE jobs > 0 ORDER BY test, opponent"
          : std::string(kOutcomeTotalsFromJobs) + " ORDER BY test, opponent";
  Statement select(*db_, sql.c_str());
  std::vector<OutcomeTotals> totals;
  while (select.Step()) {
    OutcomeTotals t;
    t.test = select.Int(0);
    t.opponent = static_cast<int>(select.Int(1));
    t.jobs = {select.Int(2), select.Int(3), select.Int(4)};
    t.wins = select.Int(5);
    t.draws = select.Int(6);
    t.losses = select.Int(7);
    t.goal_diff_sum = select.Int(8);
    t.goal_diff_squares = select.Int(9);
    totals.push_back(std::move(t));
  }
  return totals;
}

std::vector<FailedAttempt> RunStore::LatestFailures(int limit) const {
  // The terms of attempts_unsuccessful's WHERE, so that SQLite walks that index backwards.
  Statement select(*db_,
                   "SELECT a.job, a.attempt, a.worker, a.result, a.detail, a.ended_at, j.test, "
                   "j.opponent, j.game FROM attempts a JOIN jobs j ON j.job = a.job "
                   "WHERE a.result IS NOT NULL AND a.result <> 'ok' AND a.result <> 'cancelled' "
                   "ORDER BY a.ended_at DESC, a.job DESC, a.attempt DESC LIMIT ?1");
  select.Bind(1, limit);
  std::vector<FailedAttempt> failures;
  while (select.Step()) {
    FailedAttempt f;
    f.attempt.job = select.Int(0);
    f.attempt.attempt = static_cast<int>(select.Int(1));
    f.attempt.worker = select.Text(2);
    f.attempt.result = select.Text(3);
    f.attempt.detail = select.Text(4);
    f.ended_at = select.Text(5);
    f.test = select.Int(6);
    f.opponent = static_cast<int>(select.Int(7));
    f.game = static_cast<int>(select.Int(8));
    failures.push_back(std::move(f));
  }
  return failures;
}

bool RunStore::HasWorker(const std::string& name) const {
  Statement find(*db_,
                 "SELECT EXISTS (SELECT 1 FROM attempts WHERE worker = ?1) "
                 "OR EXISTS (SELECT 1 FROM jobs WHERE worker = ?1)");
  find.Bind(1, name);
  return SingleInt(find) != 0;
}

std::vector<std::string> RunStore::WorkerNames() const {
  Statement select(*db_, "SELECT DISTINCT worker FROM attempts ORDER BY worker");
  std::vector<std::string> names;
  while (select.Step()) {
    names.push_back(select.Text(0));
  }
  return names;
}

void RunStore::ReadConsistently(const std::function<void()>& reads) const {
  ReadTransaction snapshot(*db_);
  reads();
}

void RunStore::ReadTable(const std::string& table,
                         const std::function<void(const std::vector<std::string>&)>& header,
                         const std::function<void(const std::vector<StoredValue>&)>& row) const {
  // The names come from this fixed list, never from the caller's text, so they are safe in SQL.
  static const std::map<std::string, std::string> kOrder = {{"meta", "key"},
                                                            {"tests", "test"},
                                                            {"constraints", "id"},
                                                            {"jobs", "job"},
                                                            {"attempts", "job, attempt"},
                                                            {"workers", "worker"},
                                                            {"events", "id"}};
  const auto order = kOrder.find(table);
  if (order == kOrder.end()) {
    throw std::invalid_argument("no table '" + table + "' in a run database");
  }
  const std::string sql = "SELECT * FROM " + table + " ORDER BY " + order->second;
  Statement select(*db_, sql.c_str());
  sqlite3_stmt* raw = select.handle();
  const int columns = sqlite3_column_count(raw);
  std::vector<std::string> names;
  for (int i = 0; i < columns; ++i) {
    names.emplace_back(sqlite3_column_name(raw, i));
  }
  header(names);
  std::vector<StoredValue> values(static_cast<size_t>(columns));
  while (select.Step()) {
    for (int i = 0; i < columns; ++i) {
      switch (sqlite3_column_type(raw, i)) {
        case SQLITE_NULL:
          values[i] = std::monostate();
          break;
        case SQLITE_INTEGER:
          values[i] = select.Int(i);
          break;
        case SQLITE_FLOAT:
          values[i] = select.Real(i);
          break;
        default:
          values[i] = select.Text(i);
          break;
      }
    }
    row(values);
  }
}

}  // namespace dca
