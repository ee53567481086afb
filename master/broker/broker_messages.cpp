// The broker's handling of what workers send: hello, ready and result (docs/protocol.md).
#include <spdlog/spdlog.h>

#include "common/secret_tokens.h"
#include "master/broker/broker.h"
#include "master/broker/broker_internal.h"

namespace dca {

void Broker::Handle(const std::string& peer, std::string_view frame, const std::string& key) {
  std::vector<wire::Message> messages;
  try {
    messages = wire::DecodeFrame(frame);
  } catch (const wire::WireError& e) {
    Drop(peer, e.what());
    return;
  }
  for (const wire::Message& message : messages) {
    Handle(peer, message, key);
  }
}

void Broker::Handle(const std::string& peer, const wire::Message& message, const std::string& key) {
  if (const auto* hello = std::get_if<wire::Hello>(&message)) {
    OnHello(peer, *hello, key);
    return;
  }
  auto it = sessions_.find(peer);
  if (it == sessions_.end()) {
    Drop(peer, std::string(wire::TypeName(message)) + " before hello");
    return;
  }
  Session& session = it->second;
  session.last_heard = Clock::now();
  if (const auto* ready = std::get_if<wire::Ready>(&message)) {
    OnReady(session, *ready);
  } else if (const auto* result = std::get_if<wire::Result>(&message)) {
    OnResult(session, *result);
  } else if (std::holds_alternative<wire::Heartbeat>(message)) {
    // liveness only
  } else if (std::holds_alternative<wire::Bye>(message)) {
    stats_.slots -= session.counted_slots();
    session.leaving = true;
    spdlog::info("worker {} is leaving ({} games still running)", session.Describe(),
                 session.leased.size());
  } else {
    Drop(peer, "unexpected " + std::string(wire::TypeName(message)) + " from a worker");
  }
}

void Broker::OnHello(const std::string& peer, const wire::Hello& hello, const std::string& key) {
  if (hello.protocol != wire::kProtocolVersion) {
    spdlog::warn("refused worker {} ({}:{}): it speaks protocol {}, this master speaks {}",
                 hello.worker, hello.host, hello.pid, hello.protocol, wire::kProtocolVersion);
    Send(peer,
         wire::Refuse{"worker speaks protocol " + std::to_string(hello.protocol) +
                      ", this master speaks protocol " + std::to_string(wire::kProtocolVersion)});
    return;
  }
  if (std::find(hello.runners.begin(), hello.runners.end(), options_.runner_kind) ==
      hello.runners.end()) {
    Send(peer, wire::Refuse{"this run needs the " + options_.runner_kind +
                            " runner, which the worker does not have"});
    return;
  }
  // Who it is: the name its key has in authorized_workers; what it says only without keys or
  // with a key listed without a name (shared by several workers).
  std::string identity = hello.worker;
  bool authenticated = false;
  if (options_.keys) {
    const auto listed = options_.keys->authorized_workers.find(key);
    if (listed == options_.keys->authorized_workers.end()) {
      // A connection made before its key was removed: ZeroMQ asks the ZAP handler only once.
      spdlog::warn("refused worker {} ({}:{}): its key is no longer in {}", hello.worker,
                   hello.host, hello.pid, options_.keys->authorized_workers_file.string());
      Send(peer, wire::Refuse{"this worker's key is no longer in the master's authorized_workers"});
      return;
    }
    if (!listed->second.empty()) {
      identity = listed->second;
      authenticated = true;
    }
  }
  if (auto old = sessions_.find(peer); old != sessions_.end()) {
    // A second hello on one connection starts it afresh; its old leases are not its fault.
    for (int64_t id : std::set<int64_t>(old->second.leased)) {
      if (auto job = jobs_.find(id); job != jobs_.end() && job->second.leased_peer == peer) {
        Requeue(job->second, &old->second, "abandoned", false);
      }
    }
    EraseSession(old);
  }
  Session session;
  session.peer = peer;
  session.identity = identity;
  session.key = key;
  session.name = hello.worker;
  session.host = hello.host;
  session.pid = hello.pid;
  session.reads_batches = hello.batches;
  session.quarantined = books_[identity].quarantined;
  session.last_heard = session.last_sent = Clock::now();
  pending_.seen.push_back({identity, authenticated, hello.host});
  const std::string described = session.Describe();
  sessions_.emplace(peer, std::move(session));
  stats_.workers = static_cast<int>(sessions_.size());
  Send(peer, wire::Welcome{wire::kProtocolVersion, options_.run_name, options_.runner,
                           options_.heartbeat_ms, options_.liveness, true});
  spdlog::info("worker {} connected{}", described,
               books_[identity].quarantined
                   ? "; it is in quarantine and gets no games (dca-master release --worker " +
                         identity + " lets it play again)"
                   : "");
}

void Broker::OnReady(Session& session, const wire::Ready& ready) {
  if (ready.slots != session.slots) {
    pending_.offers.push_back({session.name, ready.slots});  // the workers' page shows them
  }
  stats_.slots -= session.counted_slots();
  session.slots = ready.slots;
  stats_.slots += session.counted_slots();
  session.prefetch = ready.prefetch;
  NoteCredit(session);
  spdlog::info("worker {} offers {} slots{}", session.Describe(), ready.slots,
               ready.prefetch > 0 ? fmt::format(" and {} jobs of prefetch", ready.prefetch) : "");
}

void Broker::OnResult(Session& session, const wire::Result& result) {
  // Whatever happens to the result, the game no longer occupies this connection's slot.
  stats_.busy -= static_cast<int>(session.leased.erase(result.job));
  NoteCredit(session);
  carried_.erase(result.job);
  const bool was_cancelled = cancelled_.erase(result.job) > 0;

  auto it = jobs_.find(result.job);
  std::optional<JobRecord> stored;
  JobRecord* record = nullptr;
  if (it != jobs_.end()) {
    record = &it->second.record;
  } else {
    // A job of an earlier test or an earlier master: the store knows it.
    stored = store_.LoadJob(result.job);
    if (!stored) {
      Drop(session.peer, "result for job " + std::to_string(result.job) + ", which does not exist");
      return;
    }
    record = &*stored;
  }
  // Only whoever holds a lease knows its token: a result without the right one is forged (or
  // garbage), whatever its worker says it is.
  auto token = record->lease_tokens.find(result.attempt);
  if (token == record->lease_tokens.end() || !SameToken(token->second, result.lease)) {
    ++stats_.forged;
    spdlog::warn(
        "dropped a result of job {} attempt {} from {}: its lease token matches no lease of the "
        "job ({} such results so far)",
        result.job, result.attempt, session.Describe(), stats_.forged);
    return;
  }
  pending_acks_[session.peer].push_back(result.job);
  if (record->state != "queued") {
    ++stats_.duplicates;
    spdlog::info("dropped a late result of job {} from {}: the job is {} already", result.job,
                 session.Describe(), record->state);
    return;
  }

  if (result.outcome) {
    // A late result of a lease already ended (lost, then answered) was counted when it ended.
    if (it != jobs_.end() && it->second.leased_peer == session.peer) {
      NoteLeaseEnded(*record, "");
    }
    record->state = "done";
    record->outcome = result.outcome;
    record->worker = session.identity;
    pending_.ended.push_back(Ended(result.job, result.attempt, session.identity, "ok", "", false));
    pending_.done.push_back({result.job, result.attempt, session.identity, *result.outcome});
    ++stats_.results;
    NoteResult(session, true, nullptr);
    if (it != jobs_.end()) {
      it->second.leased_peer.clear();
      open_ -= !it->second.speculative;
    }
    return;
  }

  const wire::Failure& failure = *result.failure;
  if (was_cancelled && it == jobs_.end()) {
    // The master's own cancel, answered: the lease ended "cancelled" when it was sent.
    spdlog::debug("job {} attempt {} cancelled on {}: {}", result.job, result.attempt,
                  session.Describe(), failure.detail);
    return;
  }
  ++stats_.failures;
  spdlog::warn("job {} attempt {} failed on {}: {}: {}", result.job, result.attempt,
               session.Describe(), failure.kind, failure.detail);
  const bool no_fault = failure.kind == "abandoned" || failure.kind == "cancelled";
  if (!no_fault) {
    NoteResult(session, false, &failure);
  }
  // A quarantined worker's failures count against a job once: the first tells that the game
  // failed there, the rest only that the worker is broken.
  bool counts = !no_fault;
  if (it != jobs_.end()) {
    std::vector<std::string>& failed_on = it->second.failed_on;
    const bool failed_here_before =
        std::find(failed_on.begin(), failed_on.end(), session.identity) != failed_on.end();
    if (counts && failed_here_before && books_[session.identity].quarantined) {
      counts = false;
    }
    if (!no_fault && !failed_here_before) {
      failed_on.push_back(session.identity);
    }
    if (!no_fault) {
      it->second.failed_at = Clock::now();
    }
  }
  if (options_.fatal_failures.contains(failure.kind)) {
    pending_.ended.push_back(
        Ended(result.job, result.attempt, session.identity, failure.kind, failure.detail, true));
    CommitAndFlush();
    throw BrokerError("worker " + session.Describe() + " reports " + failure.kind +
                      ", which would fail every game of this run: " + failure.detail +
                      "\nfix the config and run the same command to resume");
  }
  if (it == jobs_.end()) {
    // Not part of this test (a stale failure after a restart, or a game the master cancelled);
    // the job is played again when its test comes.
    pending_.ended.push_back(
        Ended(result.job, result.attempt, session.identity, failure.kind, failure.detail, counts));
    return;
  }
  if (it->second.leased_peer == session.peer && record->attempts == result.attempt) {
    it->second.leased_peer.clear();
    // Neither a worker stopping nor the master's own cancel is the job's fault.
    Requeue(it->second, nullptr,
            failure.kind + ": " + failure.detail + (counts || no_fault ? "" : " (not counted)"),
            counts);
  } else {
    pending_.ended.push_back(
        Ended(result.job, result.attempt, session.identity, failure.kind, failure.detail, counts));
  }
}

}  // namespace dca
