// Speculative games: what idle slots play of Evaluator::Anticipate's list, and what becomes of
// them when the search asks (adopted) or does not (cancelled).
#include <spdlog/spdlog.h>

#include "master/broker/broker.h"
#include "master/broker/broker_internal.h"

namespace dca {

void Broker::DispatchSpeculative(std::vector<std::pair<std::string, wire::Job>>& outgoing) {
  while (!speculative_queue_.empty()) {
    // A connection with an idle slot has credit, so it is in line.
    size_t idle = 0;
    for (const Session* session : wanting_) {
      idle += static_cast<size_t>(session->idle_slots());
    }
    if (idle == 0) {
      return;
    }
    // Into the store only now, so a speculative game that never starts leaves no trace.
    std::vector<MatchJob> batch;
    while (batch.size() < idle && !speculative_queue_.empty()) {
      batch.push_back(std::move(speculative_queue_.front()));
      speculative_queue_.pop_front();
    }
    std::vector<OpenJob*> fresh;
    for (JobRecord& record : store_.EnsureJobs(batch, RunStore::OnConflict::kLeaveOut)) {
      if (record.state != "queued" || jobs_.contains(record.id)) {
        continue;  // played before, or already part of this Play
      }
      const int64_t id = record.id;
      speculative_records_.push_back(std::move(record));
      fresh.push_back(
          &jobs_.emplace(id, OpenJob{speculative_records_.back(), "", true, {}, {}}).first->second);
    }
    // Round robin, as for the jobs asked for.
    size_t next = 0;
    for (bool gave = true; next < fresh.size() && gave;) {
      gave = false;
      for (Session* session : wanting_) {
        if (next < fresh.size() && session->idle_slots() > 0) {
          Lease(*session, *fresh[next++], outgoing);
          ++stats_.speculative;
          gave = true;
        }
      }
    }
  }
}

void Broker::AdoptOrCancelCarried() {
  if (carried_.empty()) {
    return;
  }
  // A job the new Play asks for, either way, keeps its running game.
  std::map<std::tuple<int64_t, int, int>, int64_t> carried_by_key;
  for (const auto& [id, carried] : carried_) {
    const MatchJob& m = carried.record.match;
    carried_by_key.emplace(std::tuple{m.test, m.opponent, m.game_index}, id);
  }
  for (auto& [id, job] : jobs_) {
    auto carried = carried_.find(id);
    if (carried != carried_.end() && job.record.state == "queued" &&
        sessions_.contains(carried->second.peer)) {
      job.leased_peer = carried->second.peer;
      carried_.erase(carried);
    }
  }
  std::deque<MatchJob> still_queued;
  for (MatchJob& match : speculative_queue_) {
    auto key = carried_by_key.find({match.test, match.opponent, match.game_index});
    auto carried = key == carried_by_key.end() ? carried_.end() : carried_.find(key->second);
    if (carried == carried_.end() || carried->second.record.match.design != match.design ||
        !sessions_.contains(carried->second.peer)) {
      still_queued.push_back(std::move(match));  // a guess at another design point is not it
      continue;
    }
    speculative_records_.push_back(std::move(carried->second.record));
    jobs_.emplace(carried->first,
                  OpenJob{speculative_records_.back(), carried->second.peer, true, {}, {}});
    carried_.erase(carried);
  }
  speculative_queue_ = std::move(still_queued);
  CancelCarried("the search asked for other games");
}

void Broker::CancelCarried(const std::string& why) {
  std::map<std::string, wire::Cancel> cancels;  // by peer
  for (const auto& [id, carried] : carried_) {
    const JobRecord& record = carried.record;
    // The lease ends now: whatever the worker does with it, nothing waits for it. A result that
    // still comes is stored like any other.
    const auto holder = record.leased_to.find(record.attempts);
    pending_.ended.push_back(Ended(id, record.attempts,
                                   holder != record.leased_to.end() ? holder->second : "",
                                   "cancelled", why, false));
    cancels[carried.peer].jobs.push_back(id);
    cancelled_.insert(id);
    ++stats_.cancelled;
  }
  carried_.clear();
  if (cancels.empty()) {
    return;
  }
  CommitIfDue(true);
  for (auto& [peer, cancel] : cancels) {
    Send(peer, std::move(cancel));
  }
}

}  // namespace dca
