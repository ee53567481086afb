// The master's side of the wire: a ROUTER socket that leases match jobs to worker connections
// within their credit, watches their heartbeats, re-queues the leases of silent ones, keeps the
// first valid result of every job, and acknowledges results only once they are in the store.
// docs/protocol.md is the contract.
#pragma once

#include <atomic>
#include <chrono>
#include <deque>
#include <filesystem>
#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <set>
#include <stdexcept>
#include <string>
#include <unordered_map>
#include <vector>

#include <nlohmann/json.hpp>
#include <zmq.hpp>

#include "common/transport/curve.h"
#include "common/wire/messages.h"
#include "master/store/run_store.h"

namespace dca {

struct BrokerOptions {
  std::string endpoint = "tcp://127.0.0.1:*";
  std::optional<transport::ServerKeys> keys;
  bool insecure = false;  // allow an endpoint other users can reach (TCP) without keys
  std::string run_name;
  nlohmann::json runner;  // sent in welcome
  std::string runner_kind = "surrogate";
  int heartbeat_ms = 1000;
  int liveness = 5;
  int max_attempts = 3;
  bool allow_failed_games = false;
  // Failure kinds that will fail every game of the run (a configuration error): the first one
  // stops the run with its detail instead of burning attempts.
  std::set<std::string> fatal_failures = {"bad_server_parameter"};
  std::chrono::milliseconds commit_interval{50};
  size_t commit_batch = 2000;
  // SIGHUPs so far (the master's handler counts them): each one reloads authorized_workers,
  // which is also reloaded when it changes. Null: only when it changes.
  const std::atomic<int>* reload_requests = nullptr;
  // On a stop, lease nothing more and wait this long for the games in progress to end before
  // the workers are told to stop (0: stop at once, abandoning them).
  std::chrono::milliseconds drain{0};
  // A worker whose last this many results failed, while other workers' games succeed, is
  // quarantined (docs/protocol.md, bad workers); 0 turns quarantine off.
  int quarantine_after = 3;
};

// The run cannot go on: a job failed max_attempts times and failed games are not allowed, or
// the ZAP handler died.
class BrokerError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// The master was asked to stop (SIGINT/SIGTERM); everything finished so far is stored.
class Interrupted : public std::runtime_error {
 public:
  Interrupted() : std::runtime_error("interrupted") {}
};

struct BrokerStats {
  int64_t results = 0;      // results counted
  int64_t duplicates = 0;   // results dropped because the job already had one
  int64_t malformed = 0;    // frames dropped as malformed or unexpected
  int64_t lost_leases = 0;  // leases re-queued because their worker went silent
  int64_t failures = 0;     // failure results
  int64_t forged = 0;       // results dropped because their lease token matched no lease
  int64_t revoked = 0;      // connections ended because their key left authorized_workers
  int quarantined = 0;      // worker identities in quarantine
  int64_t commits = 0;      // store transactions of game writes (the batches)
  int64_t speculative = 0;  // leases of speculative jobs (Play's `speculative`)
  int64_t cancelled = 0;    // ... of those, cancelled because the search did not ask for them
  int workers = 0;          // connections welcomed and alive
  int slots = 0;            // their slots
  int busy = 0;             // leased jobs
  // Slot utilisation since the master started: slot-seconds available to the run and those
  // spent on a leased job (sampled after each round of leases while the broker plays jobs; the
  // pauses between tests, when the search decides, count as idle).
  double slot_seconds = 0.0;
  double busy_slot_seconds = 0.0;
  // Who can join, for `status`: "curve" (allow-listed keys), "private" (an ipc socket only
  // this user can reach) or "insecure" (anyone who can reach the endpoint), set by Bind.
  std::string link;
  std::string endpoint;
};

class LeaseTokens;  // broker.cpp: the random lease tokens

// The counters as `dca-master status` reads them from the store's "broker" info.
nlohmann::json StatusJson(const BrokerStats& stats);

class Broker {
 public:
  Broker(zmq::context_t& context, BrokerOptions options, RunStore& store);
  ~Broker();
  Broker(const Broker&) = delete;
  Broker& operator=(const Broker&) = delete;

  // Starts the ZAP handler (with keys) and binds. Throws std::runtime_error when an endpoint
  // other users can reach (TCP, loopback too) is asked for without keys and without insecure.
  void Bind();
  // The endpoint actually bound (with the port chosen for "tcp://127.0.0.1:*").
  std::string endpoint() const { return endpoint_; }

  // Plays the jobs until every one is done (or failed, where allowed) and returns them with
  // their outcomes: the same vector, updated in place, so a test of tens of thousands of games
  // is held once however long the run (memory must not grow with finished games). `progress`
  // is called about every two seconds. Throws Interrupted when `stop` becomes true, BrokerError
  // as documented above.
  //
  // `speculative` are games the search will probably ask for next. They go only to idle slots
  // (never to prefetch credit), once `jobs` has nothing left to lease, and enter the store when
  // leased; their results are stored like any other. A speculative game still running when
  // `jobs` are done carries over to the next Play, which adopts it if it asks for the job again
  // (either way) and otherwise cancels it (wire cancel; the lease ends "cancelled").
  std::vector<JobRecord> Play(
      std::vector<JobRecord> jobs, std::vector<MatchJob> speculative, const std::atomic<bool>& stop,
      const std::function<void(const BrokerStats&, int64_t done, int64_t total)>& progress);

  // Cancels the speculative games still running, tells every worker to stop and waits up to
  // `grace` for their last results (and acks them).
  void StopWorkers(const std::string& reason, std::chrono::milliseconds grace);

  const BrokerStats& stats() const { return stats_; }
  // Runs the socket for `duration` without any jobs: answers hellos and heartbeats.
  void Idle(std::chrono::milliseconds duration);

 private:
  using Clock = std::chrono::steady_clock;
  struct Session;
  struct OpenJob;

  // Sends what is queued (Flush), then waits up to `timeout` for messages and handles all that
  // arrived.
  void Poll(std::chrono::milliseconds timeout);
  void Handle(const std::string& peer, std::string_view frame, const std::string& key);
  void Handle(const std::string& peer, const wire::Message& message, const std::string& key);
  // `key` is the CURVE public key the connection authenticated with (empty without keys).
  void OnHello(const std::string& peer, const wire::Hello& hello, const std::string& key);
  void OnReady(Session& session, const wire::Ready& ready);
  void OnResult(Session& session, const wire::Result& result);
  void Dispatch();
  // Leases speculative jobs to idle slots; returns the jobs to send.
  void DispatchSpeculative(std::vector<std::pair<std::string, wire::Job>>& outgoing);
  void Lease(Session& session, OpenJob& job,
             std::vector<std::pair<std::string, wire::Job>>& outgoing);
  // Takes over the speculative leases of the last Play that this one asks for; cancels the rest.
  void AdoptOrCancelCarried();
  void CancelCarried(const std::string& why);
  // What the loop does per iteration must not grow with the number of connections: with a
  // thousand of them, walks over every session on each of hundreds of iterations a second
  // were an eighth of the master's CPU (docs/benchmarks.md). So connections with credit wait
  // in a line (wanting_) for Dispatch, the slot counters change with the sessions, and the
  // walks that remain run once a tick.
  void NoteCredit(Session& session);  // puts it in line if it has credit and is not in it
  std::unordered_map<std::string, Session>::iterator EraseSession(
      std::unordered_map<std::string, Session>::iterator it);
  std::chrono::milliseconds Tick() const;  // the loop's poll timeout: heartbeat_ms / 4, <= 50 ms
  // Expires silent connections and sends due heartbeats, at most once a tick.
  void KeepSessionsAlive();
  void ExpireSilentSessions();
  void SendHeartbeats();
  // Ends the job's lease with `why` ("kind: detail") and queues it again, unless its failures
  // that `counts` reach max_attempts or, for a lease lost to the death of its worker (`death`
  // names that death), the poison rule fails it.
  void Requeue(OpenJob& job, Session* session, const std::string& why, bool counts,
               const std::string& death = "");
  // Adds an ended lease of `record` to the run's losses and the job's (the poison rule's books).
  void NoteLeaseEnded(JobRecord& record, const std::string& death);
  // Marks a job of the current Play failed for good, `why` going into the run's error.
  void Fail(JobRecord& record, const std::string& why);
  // Whether `session` may take `job` now: not a job that failed on its worker while a worker
  // it has not failed on is connected, nor within kBackToTheSameWorkerAfter of that failure.
  bool MayTake(const Session& session, const OpenJob& job) const;

  // Bad workers (docs/protocol.md): every counted result goes into the books of its worker and
  // the recent results of the run; a worker whose results keep failing while the others' do not
  // is quarantined.
  struct WorkerBook {
    int failures_in_a_row = 0;
    std::string last_failure;  // "kind: detail" of the latest
    bool quarantined = false;
  };
  void NoteResult(const Session& session, bool ok, const wire::Failure* failure);
  void CheckQuarantine(const std::string& identity);
  void Quarantine(const std::string& identity, const std::string& reason);
  void SetQuarantined(const std::string& identity, bool quarantined);
  void CheckReleases();  // quarantined workers the user released (dca-master release)
  void CheckOutliers();  // warns once of each worker whose games are out of line
  // Authorized workers: reloaded on SIGHUP or when the file changes; connections whose key
  // went are ended and their leases re-queued.
  void ReloadKeysIfDue();
  void Revoke(Session& session);
  // Takes back the leases of a connection that is going (silent, revoked): re-queues them and
  // ends its speculative ones carried over, `why` being "kind: detail", `death` naming the
  // death of its worker if it died. Returns how many were re-queued.
  int TakeBackLeases(Session& session, const std::string& why, const std::string& death = "");
  void CommitIfDue(bool force);
  // After a stop: true while the games in progress may still end (BrokerOptions::drain), with
  // nothing leased meanwhile; false once they all have or the time is over (log says which).
  bool Draining();
  // Queues a message; Flush sends the queue: one frame for all of a connection's messages if
  // its worker reads batches, one frame each otherwise. Every Poll starts with a Flush, and so
  // the broker's answers to a burst of results (acks, next jobs) leave together, after the
  // commit they wait for. Every way out of the broker flushes too.
  void Send(const std::string& peer, wire::Message message);
  void Flush();
  // Commits what is pending and sends everything queued, acks included: how the broker leaves.
  void CommitAndFlush();
  void Drop(const std::string& peer, const std::string& why);
  void AccountSlots();

  zmq::context_t& context_;
  BrokerOptions options_;
  struct KeyFileStamp {
    std::filesystem::file_time_type modified;
    uintmax_t size = 0;
    bool operator==(const KeyFileStamp&) const = default;
  };
  std::optional<KeyFileStamp> keys_stamp_;
  int reloads_seen_ = 0;
  Clock::time_point next_key_check_;
  RunStore& store_;
  std::unique_ptr<transport::ZapHandler> zap_;
  zmq::socket_t router_;
  std::string endpoint_;

  // A speculative lease that outlived its Play: the job and the connection playing it.
  struct Carried {
    JobRecord record;
    std::string peer;
  };

  std::unordered_map<std::string, Session> sessions_;  // by ZeroMQ routing id
  std::deque<Session*> wanting_;                       // sessions with credit, each at most once
  std::vector<JobRecord> records_;                     // the jobs of the current Play
  std::deque<JobRecord> speculative_records_;          // its speculative jobs in the store (stable)
  std::unordered_map<int64_t, OpenJob> jobs_;          // both by id, pointing into them
  std::deque<int64_t> queue_;                          // job ids waiting for a slot
  std::deque<MatchJob> speculative_queue_;  // speculative jobs not leased yet, likeliest first
  std::unordered_map<int64_t, Carried> carried_;  // by job id
  // Jobs whose lease the master cancelled, until their worker answers: that lease stays ended
  // "cancelled" whatever failure the worker reports (a stop abandons it too).
  std::set<int64_t> cancelled_;
  int64_t open_ = 0;   // jobs of the current Play (not speculative) neither done nor failed
  JobWrites pending_;  // not yet committed
  std::map<std::string, std::vector<int64_t>> pending_acks_;            // by peer
  std::unordered_map<std::string, std::vector<wire::Message>> outbox_;  // by peer, until Flush
  Clock::time_point last_commit_ = Clock::now();
  Clock::time_point next_keep_alive_;
  struct SlotSample {
    Clock::time_point at;
    int slots = 0;
    int busy = 0;
  };
  std::optional<SlotSample> last_account_;
  Clock::time_point last_trim_;                        // of freed heap pages (ReleaseFreedMemory)
  std::unordered_map<std::string, WorkerBook> books_;  // by worker identity
  struct RecentResult {
    std::string identity;
    bool ok = false;
  };
  std::deque<RecentResult> recent_;  // the run's latest counted results, newest last
  Clock::time_point next_release_check_;
  Clock::time_point next_outlier_check_;
  std::set<std::string> outliers_warned_;
  std::optional<Clock::time_point> drain_until_;  // set once a stop began to drain
  std::unique_ptr<LeaseTokens> tokens_;
  // The run's leases and the deaths of their workers, for the poison rule: from the store when
  // the broker starts, then kept up here. Deaths in this master's life are "identity#n".
  LeaseLosses losses_;
  int64_t deaths_ = 0;
  std::map<int64_t, std::string> failed_why_;  // the current Play's failed jobs, by id
  BrokerStats stats_;
};

}  // namespace dca
