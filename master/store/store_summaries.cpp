// The workers table and what the games come to: job counts, totals per test and per worker,
// recent activity, failures; from schema 4's summaries or an older file's jobs and attempts.
#include "master/store/run_store.h"

#include <sqlite3.h>

#include <algorithm>
#include <map>
#include <string>
#include <utility>
#include <vector>

#include "master/store/store_support.h"

namespace dca {

namespace {

using sqlite::ReadTransaction;
using sqlite::Statement;
using sqlite::Transaction;
using store::kOutcomeTotalsFromJobs;
using store::kSummariesVersion;
using store::kWorkerTotalsFromRows;
using store::SecondOf;

}  // namespace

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

WorkerGames RunStore::LoadWorkerGames() const {
  Statement select(*db_,
                   "SELECT test, opponent, game, worker, goals_for - goals_against FROM jobs "
                   "WHERE state = 'done' AND test >= 0");
  std::map<std::string, int> index;
  std::vector<WorkerGames::Game> games;
  while (select.Step()) {
    const auto [it, added] = index.try_emplace(select.Text(3), static_cast<int>(index.size()));
    games.push_back({select.Int(0), static_cast<int>(select.Int(1)),
                     static_cast<int>(select.Int(2)), it->second, static_cast<int>(select.Int(4))});
  }
  // By name, as the outliers are listed.
  WorkerGames by_name;
  std::vector<int> renamed(index.size());
  for (const auto& [name, i] : index) {
    renamed[static_cast<size_t>(i)] = static_cast<int>(by_name.workers.size());
    by_name.workers.push_back(name);
  }
  for (WorkerGames::Game& g : games) {
    g.worker = renamed[static_cast<size_t>(g.worker)];
  }
  by_name.games = std::move(games);
  return by_name;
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

}  // namespace dca
