// A worker's standing with the broker: failures that quarantine it, `dca-master release`,
// outliers among its games, a key removed from authorized_workers, and its leases taken back.
#include <spdlog/spdlog.h>

#include "master/broker/broker.h"
#include "master/broker/broker_internal.h"
#include "master/broker/outliers.h"

namespace dca {

namespace {

// How many of the other workers' latest results the quarantine rule looks at.
constexpr size_t kRecentResults = 20;
constexpr auto kKeyFileCheckEvery = std::chrono::seconds(2);
constexpr auto kOutlierCheckEvery = std::chrono::seconds(60);

}  // namespace

void Broker::NoteResult(const Session& session, bool ok, const wire::Failure* failure) {
  if (options_.quarantine_after <= 0) {
    return;
  }
  WorkerBook& book = books_[session.identity];
  if (ok) {
    book.failures_in_a_row = 0;
  } else {
    ++book.failures_in_a_row;
    book.last_failure = failure->kind + ": " + failure->detail;
  }
  recent_.push_back({session.identity, ok});
  // Enough for the last kRecentResults of every worker but one that fails fast.
  while (recent_.size() > 8 * kRecentResults) {
    recent_.pop_front();
  }
  if (!ok) {
    CheckQuarantine(session.identity);
    return;
  }
  // A success may be what shows that a failing worker is alone in failing.
  for (auto& [identity, other] : books_) {
    if (!other.quarantined && other.failures_in_a_row >= options_.quarantine_after) {
      CheckQuarantine(identity);
    }
  }
}

void Broker::CheckQuarantine(const std::string& identity) {
  WorkerBook& book = books_[identity];
  if (book.quarantined || book.failures_in_a_row < options_.quarantine_after) {
    return;
  }
  // The other workers' latest results: a failure that every worker sees is the run's (a
  // config, an opponent, a bad design), not this worker's.
  size_t others = 0, succeeded = 0;
  for (auto it = recent_.rbegin(); it != recent_.rend() && others < kRecentResults; ++it) {
    if (it->identity != identity) {
      ++others;
      succeeded += it->ok;
    }
  }
  if (succeeded < 2 || 2 * succeeded < others) {
    return;
  }
  Quarantine(identity, fmt::format("its last {} games failed (the latest: {}) while {} of the "
                                   "other workers' last {} succeeded",
                                   book.failures_in_a_row, book.last_failure, succeeded, others));
}

void Broker::Quarantine(const std::string& identity, const std::string& reason) {
  SetQuarantined(identity, true);
  pending_.quarantined.push_back({identity, reason});
  spdlog::error(
      "worker {} is quarantined: {}. It gets no more games in this run; when it is fixed, "
      "release it with dca-master release --db {} --worker {}",
      identity, reason, store_.path().string(), identity);
  store_.LogEvent("error", "worker " + identity + " quarantined: " + reason);
}

void Broker::SetQuarantined(const std::string& identity, bool quarantined) {
  WorkerBook& book = books_[identity];
  if (book.quarantined == quarantined) {
    return;
  }
  book.quarantined = quarantined;
  book.failures_in_a_row = 0;
  stats_.quarantined += quarantined ? 1 : -1;
  for (auto& [peer, session] : sessions_) {
    if (session.identity == identity) {
      stats_.slots -= session.counted_slots();
      session.quarantined = quarantined;
      stats_.slots += session.counted_slots();
      NoteCredit(session);
    }
  }
}

void Broker::CheckReleases() {
  std::set<std::string> still;
  for (const WorkerRecord& worker : store_.LoadWorkers()) {
    if (worker.quarantined()) {
      still.insert(worker.worker);
    }
  }
  std::vector<std::string> released;
  for (const auto& [identity, book] : books_) {
    // One quarantined in this master's last commit is not in the table yet.
    const bool pending = std::any_of(pending_.quarantined.begin(), pending_.quarantined.end(),
                                     [&](const auto& q) { return q.worker == identity; });
    if (book.quarantined && !still.contains(identity) && !pending) {
      released.push_back(identity);
    }
  }
  for (const std::string& identity : released) {
    SetQuarantined(identity, false);
    spdlog::info("worker {} was released from quarantine: it gets games again", identity);
  }
}

void Broker::CheckOutliers() {
  const Clock::time_point now = Clock::now();
  if (now < next_outlier_check_) {
    return;
  }
  const std::vector<WorkerOutlier> outliers = FindOutliers(store_.LoadWorkerGames());
  store_.PutInfo("outliers", OutliersJson(outliers));
  // The check reads every game: however long the run, it takes at most 0.5% of the master.
  next_outlier_check_ =
      std::max(now + kOutlierCheckEvery, Clock::now() + (Clock::now() - now) * 200);
  for (const WorkerOutlier& worker : outliers) {
    if (!worker.flagged() || !outliers_warned_.insert(worker.worker).second) {
      continue;
    }
    const std::string message = fmt::format(
        "worker {}: its games are out of line with the other workers' games of the same tests: "
        "mean paired goal difference {:+.3f} over {} games, z = {:+.1f} (the warning is past "
        "|z| {}); check that node (another rcssserver or team build, a loaded machine)",
        worker.worker, worker.mean_residual, worker.games, *worker.z, kOutlierZ);
    spdlog::warn("{}", message);
    store_.LogEvent("warn", message);
  }
}

void Broker::ReloadKeysIfDue() {
  if (!options_.keys) {
    return;
  }
  const Clock::time_point now = Clock::now();
  const bool asked =
      options_.reload_requests != nullptr && options_.reload_requests->load() != reloads_seen_;
  if (!asked && now < next_key_check_) {
    return;
  }
  next_key_check_ = now + kKeyFileCheckEvery;
  const std::filesystem::path& file = options_.keys->authorized_workers_file;
  std::error_code error;
  const KeyFileStamp stamp{std::filesystem::last_write_time(file, error),
                           std::filesystem::file_size(file, error)};
  if (!asked && keys_stamp_ == stamp) {
    return;
  }
  if (options_.reload_requests != nullptr) {
    reloads_seen_ = options_.reload_requests->load();
  }
  keys_stamp_ = stamp;
  transport::AuthorizedWorkers reloaded;
  try {
    reloaded = transport::LoadAuthorizedWorkers(file);
  } catch (const std::exception& e) {
    spdlog::error("cannot reload the authorized workers, keeping the {} keys of before: {}",
                  options_.keys->authorized_workers.size(), e.what());
    return;
  }
  options_.keys->authorized_workers = std::move(reloaded);
  zap_->SetAuthorized(transport::KeysOf(options_.keys->authorized_workers));
  spdlog::info("reloaded {}: {} authorized worker keys", file.string(),
               options_.keys->authorized_workers.size());
  std::vector<std::string> revoked;
  for (const auto& [peer, session] : sessions_) {
    if (!options_.keys->authorized_workers.contains(session.key)) {
      revoked.push_back(peer);
    }
  }
  for (const std::string& peer : revoked) {
    Revoke(sessions_.at(peer));
  }
}

int Broker::TakeBackLeases(Session& session, const std::string& why, const std::string& death) {
  int taken = 0;
  for (int64_t id : std::set<int64_t>(session.leased)) {
    auto job = jobs_.find(id);
    if (job != jobs_.end() && job->second.leased_peer == session.peer &&
        job->second.record.state == "queued") {
      ++taken;
      Requeue(job->second, &session, why, false, death);
    }
  }
  for (auto carried = carried_.begin(); carried != carried_.end();) {
    if (carried->second.peer != session.peer) {
      ++carried;
      continue;
    }
    const JobRecord& record = carried->second.record;
    pending_.ended.push_back(Ended(record.id, record.attempts, session.identity,
                                   why.substr(0, why.find(':')), why, false));
    carried = carried_.erase(carried);
  }
  return taken;
}

void Broker::Revoke(Session& session) {
  ++stats_.revoked;
  spdlog::warn(
      "worker {}: its key was removed from authorized_workers; its {} games go back to "
      "the queue and it is refused",
      session.Describe(), session.leased.size());
  TakeBackLeases(session, "revoked: the key of worker " + session.identity +
                              " was removed from authorized_workers");
  const std::string peer = session.peer;
  Send(peer, wire::Refuse{"this worker's key was removed from the master's authorized_workers"});
  EraseSession(sessions_.find(peer));
}

}  // namespace dca
