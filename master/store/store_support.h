// The run store's own helpers, shared by its .cpp files (not for other rooms, which use
// run_store.h): the SQLite connection, statements and transactions, and what several files need.
#pragma once

#include <sqlite3.h>

#include <cstdint>
#include <filesystem>
#include <functional>
#include <map>
#include <optional>
#include <string>
#include <string_view>
#include <unordered_map>

#include "master/store/run_store.h"

namespace dca {
namespace sqlite {

// Every message names the file, so a user with several runs knows which one failed.
[[noreturn]] void Throw(const std::filesystem::path& path, std::string_view what);

// One open database handle and the clock of the timestamps it writes. Not thread-safe; the
// store has a single user at a time.
class Connection {
 public:
  // Opens the file (store_support.cpp); throws StoreError when SQLite cannot.
  Connection(const std::filesystem::path& path, bool read_only, bool immutable, StoreClock clock);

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
  static std::string ImmutableUri(const std::filesystem::path& path);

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

// The first column of a pragma's single row.
int64_t PragmaInt(Connection& connection, const char* pragma);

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

// The first column of the statement's first row, 0 when it has none.
int64_t SingleInt(Statement& statement);

}  // namespace sqlite

// What more than one file of the store needs beside SQLite itself (store_support.cpp).
namespace store {

// The first version with the summaries (job_totals, worker_totals,
// recent_activity), which the queries read instead of scanning the jobs and attempts.
inline constexpr int kSummariesVersion = 4;

// The rows of job_totals computed from the jobs themselves: how version 4 fills the table for
// an older file, and what a read-only store of an older file reads instead of it.
inline constexpr const char* kOutcomeTotalsFromJobs =
    "SELECT test, opponent, COUNT(*), SUM(state = 'done'), SUM(state = 'failed'), "
    "SUM(state = 'done' AND goals_for > goals_against), "
    "SUM(state = 'done' AND goals_for = goals_against), "
    "SUM(state = 'done' AND goals_for < goals_against), "
    "SUM(CASE WHEN state = 'done' THEN goals_for - goals_against ELSE 0 END), "
    "SUM(CASE WHEN state = 'done' THEN (goals_for - goals_against) * (goals_for - goals_against) "
    "ELSE 0 END) FROM jobs GROUP BY test, opponent";

// Likewise for worker_totals (the slots a worker offered were not stored before version 4).
// A lease that was lost or cancelled was the master's doing, not a sign of its worker.
inline constexpr const char* kWorkerTotalsFromRows =
    "SELECT a.worker, NULL, a.leases, COALESCE(g.games, 0), a.first_leased_at, "
    "a.last_leased_at, MAX(a.last_seen, COALESCE(g.last_result, '')) FROM "
    "(SELECT worker, COUNT(*) AS leases, MIN(leased_at) AS first_leased_at, "
    "MAX(leased_at) AS last_leased_at, "
    "MAX(CASE WHEN result IS NULL OR result IN ('lost', 'cancelled') THEN leased_at "
    "ELSE ended_at END) AS last_seen FROM attempts GROUP BY worker) a "
    "LEFT JOIN (SELECT worker, COUNT(*) AS games, MAX(finished_at) AS last_result FROM jobs "
    "WHERE state = 'done' GROUP BY worker) g ON g.worker = a.worker";

// The meta row `key`, made or replaced.
void PutMeta(sqlite::Connection& db, const char* key, std::string_view value);
// Sets meta updated_at to now.
void Touch(sqlite::Connection& db);

// The stored text of a design point ("2 3 5 4"); throws StoreError naming `test` when malformed.
DesignPoint ParseAssignment(const std::filesystem::path& path, int test, const std::string& text);

// The second of a timestamp, "2019-07-02T08:15:30": the key of recent_activity.
std::string_view SecondOf(std::string_view timestamp);
// recent_activity holds a minute more than the longest window read from it.
std::string RecentActivityCutoff(std::string_view now);

}  // namespace store
}  // namespace dca
