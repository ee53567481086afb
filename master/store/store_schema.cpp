// Opening a run file: recognising it before SQLite touches it, refusing a damaged one, and
// creating or upgrading its schema (docs/schema.md explains every column).
#include "master/store/run_store.h"

#include <sqlite3.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cstdio>
#include <fstream>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "master/store/run_lock.h"
#include "master/store/store_support.h"

namespace dca {
namespace sqlite {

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
using store::kOutcomeTotalsFromJobs;
using store::kSummariesVersion;
using store::kWorkerTotalsFromRows;
using store::RecentActivityCutoff;

constexpr int kBusyTimeoutMs = 5000;

// The tables of version 3 (with kCreateWorkers; version 1 lacked tests.stopped, 2 the lease
// tokens and the workers); UpgradeSchema brings a new file on to the current version like any
// older one. docs/schema.md explains every column.
constexpr int kCreatedVersion = 3;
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

void UpgradeToVersion4(Connection& db) {
  db.Exec(kCreateSummaries);
  db.Exec((std::string("INSERT INTO job_totals ") + kOutcomeTotalsFromJobs).c_str());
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
  if (version < 5) {
    // The last attempt before `dca-master run --retry-failed` gave a failed job new ones; the
    // outlier check reads the games themselves now (paired by seed), not these sums.
    db.Exec("ALTER TABLE jobs ADD COLUMN retried_after INTEGER");
    db.Exec("DROP TABLE IF EXISTS worker_outcomes");
  }
  db.Exec(("PRAGMA user_version = " + std::to_string(RunStore::kSchemaVersion)).c_str());
  transaction.Commit();
}

}  // namespace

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

namespace {

// The database and its side files of an older dca (made 0644) become its owner's alone, like
// every file a master makes now (the umask of dca-master). SQLite gives new -wal and -shm
// files the main file's mode. Best effort: a file of another user stays as it is.
void MakeOwnerOnly(const std::filesystem::path& path) {
  for (const char* suffix : {"", "-wal", "-shm"}) {
    const std::string file = path.string() + suffix;
    if (struct stat info{}; ::stat(file.c_str(), &info) == 0 && (info.st_mode & 077) != 0 &&
                            info.st_uid == ::geteuid()) {
      ::chmod(file.c_str(), info.st_mode & 0700);
    }
  }
}

}  // namespace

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
  if (mode == Mode::kReadWrite) {
    MakeOwnerOnly(path);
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
      tables = {"meta",       "tests",         "constraints",    "workers",
                "job_totals", "worker_totals", "recent_activity"};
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

}  // namespace dca
