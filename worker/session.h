// The worker's side of docs/protocol.md, as a loop on the main thread: one connection to the
// master at a time (hello, welcome, ready, jobs, results, acks, heartbeats), a new connection
// with back-off when the master falls silent, every result kept until it is acknowledged, and
// the shutdown that SIGTERM/SIGINT (worker/signals.h) or a stop from the master asks for.
#pragma once

#include <chrono>
#include <cstdint>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <utility>

#include <nlohmann/json.hpp>
#include <zmq.hpp>

#include "common/transport/curve.h"
#include "common/wire/messages.h"
#include "worker/connection.h"
#include "worker/options.h"
#include "worker/runner_factory.h"
#include "worker/slot_pool.h"

namespace dca::worker {

// "address HOST port PORT (tcp://HOST:PORT)" for a TCP endpoint, else the endpoint itself.
std::string DescribeEndpoint(const std::string& endpoint);

class Session {
 public:
  // `keys` are the loaded CURVE keys when options.keys is set. `host` and `pid` go into hello.
  Session(WorkerOptions options, std::optional<transport::ClientKeys> keys, std::string host,
          int64_t pid);
  ~Session();
  Session(const Session&) = delete;
  Session& operator=(const Session&) = delete;

  // Runs until the worker should exit and returns its exit code: 0 after a stop or a signal,
  // 3 when the master refuses the worker or its runner cannot be played here. Throws
  // std::invalid_argument for an endpoint ZeroMQ rejects.
  int Run();

 private:
  using JobKey = std::pair<int64_t, int>;  // job id, attempt
  enum class Link { kDown, kHelloSent, kWelcomed };
  enum class Stopping { kNo, kFinish, kAbandon };
  // A job handed to the slot pool: the connection it came on (to know whose credit it
  // uses) and the run it belongs to (results of a run the master no longer serves are dropped).
  struct InPool {
    int connection = 0;
    int run = 0;
  };

  void Step();
  void Connect();
  void Disconnect(Clock::time_point now);
  // Ends the session when options_.connect_timeout has passed without a master: from the start,
  // or from the loss of one (in a Slurm job: its node died, and the job must end or requeue).
  void CheckReached(Clock::time_point now);
  void Send(wire::Message message);  // queued until the next step's poll (Connection::Flush)

  void OnFrame(const Connection::Received& received);
  void OnMessage(const wire::Message& message);
  void OnWelcome(const wire::Welcome& welcome);
  void OnJob(const wire::Job& job);
  void OnAck(const wire::Ack& ack);
  void OnCancel(const wire::Cancel& cancel);
  void OnPoolResult(const wire::Result& result);

  // Keeps a result until acknowledged and sends it if a master is listening.
  void Report(const wire::Result& result);
  // Sends ready when more slots are free for this connection than it was told.
  void TopUpCredit();
  void BeginShutdown(Stopping mode, const std::string& why);
  void CheckSignals();
  void CheckExit(Clock::time_point now);
  void LogProgress(Clock::time_point now, bool force);
  std::chrono::milliseconds PollTimeout(Clock::time_point now) const;
  std::chrono::milliseconds Silence() const;  // liveness x heartbeat_ms

  WorkerOptions options_;
  std::optional<transport::ClientKeys> keys_;
  std::string name_;
  std::string host_;
  int64_t pid_;

  // Declared first so that it outlives every socket below.
  zmq::context_t context_;
  std::unique_ptr<SlotPool> pool_;  // started at the first welcome, which sets the slots
  std::unique_ptr<Connection> connection_;
  Link link_ = Link::kDown;
  bool first_connect_done_ = false;
  int connections_ = 0;  // welcomes so far; numbers the connections
  Clock::time_point reconnect_at_;
  std::chrono::seconds backoff_{1};

  // From the latest welcome; the protocol's defaults until the first one.
  int heartbeat_ms_ = 1000;
  int liveness_ = 5;
  std::string run_;
  nlohmann::json runner_spec_;
  std::shared_ptr<const RunnerFactory> factory_;
  int runs_ = 0;  // numbers the runs served, for InPool::run

  int slots_ = 0;
  int credit_ = 0;  // slots + prefetch announced (ready) on the current connection
  std::map<JobKey, InPool> in_pool_;
  std::map<JobKey, wire::Result> unacknowledged_;

  Stopping stopping_ = Stopping::kNo;
  int signals_seen_ = 0;
  bool bye_sent_ = false;  // on the current connection
  std::optional<Clock::time_point> ack_deadline_;
  std::optional<int> exit_code_;

  int64_t games_done_ = 0;
  int64_t games_failed_ = 0;  // not counting cancelled ones: the master asked for those
  int64_t games_cancelled_ = 0;
  int64_t games_at_last_log_ = 0;
  Clock::time_point last_log_;
  // Since when no master has welcomed this worker: its start, then each loss of the master;
  // unset while welcomed.
  std::optional<Clock::time_point> unreached_since_;
};

}  // namespace dca::worker
