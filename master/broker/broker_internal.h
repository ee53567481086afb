// What the broker's files share: its state of a worker connection and of an open job, and the
// end of a lease as the store records it. The broker's own, included by nothing else.
#pragma once

#include <algorithm>
#include <chrono>
#include <cstdint>
#include <set>
#include <string>
#include <vector>

#include "master/broker/broker.h"

namespace dca {

struct Broker::Session {
  std::string peer;      // ZeroMQ routing id
  std::string identity;  // who it is for the books: its key's name, else hello.worker
  std::string key;       // the CURVE key it authenticated with; empty without keys
  std::string name;      // hello.worker
  std::string host;
  int64_t pid = 0;
  int slots = 0;     // 0 until ready
  int prefetch = 0;  // jobs it wants queued behind its slots (ready.prefetch)
  bool leaving = false;
  bool quarantined = false;    // its worker is: it gets no leases
  bool reads_batches = false;  // hello.batches
  bool wanting = false;        // in the broker's line of connections with credit (wanting_)
  std::set<int64_t> leased;
  Clock::time_point last_heard;
  Clock::time_point last_sent;

  // What stats_.slots counts of it: the slots of a leaving or quarantined worker are not the
  // run's.
  bool takes_jobs() const { return !leaving && !quarantined; }
  int counted_slots() const { return takes_jobs() ? slots : 0; }
  int credit() const {
    return takes_jobs() ? std::max(0, slots + prefetch - static_cast<int>(leased.size())) : 0;
  }
  // Slots with no game: what speculative games may use. Prefetch credit stays for the games
  // the search does ask for, which would otherwise queue behind speculative ones.
  int idle_slots() const {
    return takes_jobs() ? std::max(0, slots - static_cast<int>(leased.size())) : 0;
  }
  std::string Describe() const {
    const std::string where = host + ":" + std::to_string(pid);
    return identity == name ? identity + " (" + where + ")"
                            : identity + " (" + name + " on " + where + ")";
  }
};

struct Broker::OpenJob {
  JobRecord& record;        // in records_ or speculative_records_, stable during a Play
  std::string leased_peer;  // the connection holding the current lease, if any
  bool speculative = false;
  std::vector<std::string> failed_on;  // workers whose game of it failed, in this master's life
  std::chrono::steady_clock::time_point failed_at;  // the latest of those failures
};

// The end of a lease, as the store records it.
inline AttemptRecord Ended(int64_t job, int attempt, std::string worker, std::string result,
                           std::string detail, bool counts) {
  AttemptRecord a;
  a.job = job;
  a.attempt = attempt;
  a.worker = std::move(worker);
  a.result = std::move(result);
  a.detail = std::move(detail);
  a.counts = counts;
  return a;
}

}  // namespace dca
