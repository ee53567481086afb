// The games: creating and reading jobs with their attempts, the broker's Commit of leases, results
// and workers in one transaction with the summaries it changes, and the leases left open.
#include "master/store/run_store.h"

#include <sqlite3.h>

#include <algorithm>
#include <array>
#include <bit>
#include <charconv>
#include <map>
#include <string>
#include <tuple>
#include <utility>
#include <vector>

#include "master/store/store_support.h"

namespace dca {

namespace {

using sqlite::Connection;
using sqlite::ReadTransaction;
using sqlite::Statement;
using sqlite::Transaction;
using store::ParseAssignment;
using store::PutMeta;
using store::RecentActivityCutoff;
using store::SecondOf;
using store::Touch;

// Changes to the summaries within one transaction, added up and written at its end: a batch of
// games touches a few rows of them, so each row is written once per batch, not once per game.
class SummaryChanges {
 public:
  void AddJobs(int64_t test, int opponent, int64_t jobs) { jobs_[{test, opponent}].jobs += jobs; }
  // `sign` -1 takes a job's state out again (a parked job leaves its test).
  void AddDone(int64_t test, int opponent, int goals_for, int goals_against, int sign = 1) {
    JobDelta& d = jobs_[{test, opponent}];
    const int64_t diff = goals_for - goals_against;
    d.done += sign;
    (diff > 0 ? d.wins : diff == 0 ? d.draws : d.losses) += sign;
    d.goal_diff_sum += sign * diff;
    d.goal_diff_squares += sign * diff * diff;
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
  struct WorkerDelta {
    int64_t leases = 0, games = 0;
    bool leased = false;
    std::optional<int> slots;
  };
  WorkerDelta& Worker(const std::string& name) { return workers_[name]; }

  std::map<std::pair<int64_t, int>, JobDelta> jobs_;
  std::map<std::string, WorkerDelta> workers_;
};

// The job columns ReadJob reads, of the jobs table as `j` (a file before version 5 was never
// retried).
std::string SelectJobs(int schema_version) {
  return std::string(
             "SELECT j.job, j.test, j.opponent, j.game, j.seed, j.side, j.assignment, j.state, "
             "j.worker, j.goals_for, j.goals_against, j.duration_s, j.finished_at, ") +
         (schema_version >= 5 ? "j.retried_after" : "NULL") + " FROM jobs j";
}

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
  if (!row.IsNull(13)) {
    job.retried_after = static_cast<int>(row.Int(13));
  }
  return job;
}

// The attempt columns AddAttempt reads, of the attempts table as `a`: job, attempt, worker,
// result, detail, lease, counts, ended_at. A file before version 3 has no tokens, and its counts
// follow the rule it was written by.
std::string AttemptColumns(int schema_version) {
  return schema_version >= 3
             ? "a.job, a.attempt, a.worker, a.result, a.detail, a.lease, a.counts, a.ended_at"
             : "a.job, a.attempt, a.worker, a.result, a.detail, NULL, "
               "(a.result NOT IN ('ok', 'abandoned', 'cancelled')), a.ended_at";
}

// Adds one attempt row (AttemptColumns) to its job, in the order of the attempts: the attempt
// count, who held each lease with which token, and since the last retry the failures that count
// against it, its losses and the latest failure.
void AddAttempt(const Statement& row, JobRecord& job) {
  const int attempt = static_cast<int>(row.Int(1));
  job.leased_to[attempt] = row.Text(2);
  if (!row.IsNull(5)) {
    job.lease_tokens[attempt] = row.Text(5);
  }
  job.attempts = std::max(job.attempts, attempt);
  if (row.IsNull(3) || attempt <= job.retried_after) {
    return;  // still leased, or before a retry
  }
  const std::string result = row.Text(3);
  if (result == "cancelled") {
    return;  // a cancelled speculative game was the master's choice, not the job's failure
  }
  if (!job.losses.empty()) {
    ++job.leases_after_first_loss;
  }
  if (result == "ok") {
    return;
  }
  const std::string detail = row.Text(4);
  if (IsWorkerDeath(result, detail)) {
    job.losses.push_back({row.Text(2), row.Text(2) + "@" + row.Text(7)});
  }
  // A lost lease counted in files of before: it never counts now, whatever the file says.
  const bool counts = result != "lost" && !row.IsNull(6) && row.Int(6) != 0;
  job.failures += counts;
  if (!job.last_failure || job.last_failure->attempt < attempt) {
    job.last_failure = AttemptRecord{job.id, attempt, row.Text(2), result, detail, "", counts};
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

}  // namespace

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
      *db_, (SelectJobs(schema_version_) + " WHERE j.test = ?1 AND j.opponent = ?2 AND j.game = ?3")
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
          summaries.AddDone(test, record.match.opponent, record.outcome->goals_for,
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
  std::string jobs_sql = SelectJobs(schema_version_) + where + order;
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
  Statement select(*db_, (SelectJobs(schema_version_) + " WHERE j.job = ?1").c_str());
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
        summaries.AddDone(done.Int(0), static_cast<int>(done.Int(1)), d.outcome.goals_for,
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

bool IsWorkerDeath(const std::string& result, const std::string& detail) {
  return result == "lost" && detail.rfind("lost: worker ", 0) == 0;
}

int64_t RunStore::RetryFailedJobs() {
  RequireWritable("retry failed jobs");
  Transaction transaction(*db_);
  Statement failed(*db_,
                   "SELECT j.job, j.test, j.opponent, "
                   "(SELECT COALESCE(MAX(a.attempt), 0) FROM attempts a WHERE a.job = j.job) "
                   "FROM jobs j WHERE j.state = 'failed'");
  struct Failed {
    int64_t job = 0, test = 0;
    int opponent = 0;
    int64_t last_attempt = 0;
  };
  std::vector<Failed> jobs;
  while (failed.Step()) {
    jobs.push_back({failed.Int(0), failed.Int(1), static_cast<int>(failed.Int(2)), failed.Int(3)});
  }
  Statement retry(*db_, "UPDATE jobs SET state = 'queued', retried_after = ?2 WHERE job = ?1");
  SummaryChanges summaries;
  for (const Failed& job : jobs) {
    retry.Bind(1, job.job).Bind(2, job.last_attempt).Run();
    retry.Reset();
    summaries.AddFailed(job.test, job.opponent, -1);
  }
  if (!jobs.empty()) {
    summaries.Write(*db_, db_->Now());
    Touch(*db_);
  }
  transaction.Commit();
  return static_cast<int64_t>(jobs.size());
}

LeaseLosses RunStore::LoadLeaseLosses() const {
  // In the order of the attempts' primary key: SQLite sorts nothing.
  Statement select(*db_, (std::string("SELECT job, worker, ended_at, ") + kWorkerDeathSql +
                          " FROM attempts WHERE ended_at IS NOT NULL AND result <> 'cancelled' "
                          "ORDER BY job, attempt")
                             .c_str());
  LeaseLosses losses;
  int64_t job = -1;
  bool lost_before = false;
  while (select.Step()) {
    if (select.Int(0) != job) {
      job = select.Int(0);
      lost_before = false;
    }
    const bool death = select.Int(3) != 0;
    ++losses.leases;
    losses.lost += death;
    if (lost_before) {
      ++losses.re_leases;
      if (death) {
        ++losses.re_lost;
        ++losses.re_lost_by_death[select.Text(1) + "@" + select.Text(2)];
      }
    } else if (death) {
      lost_before = true;
      ++losses.jobs_lost;
    }
  }
  return losses;
}

}  // namespace dca
