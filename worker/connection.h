// One DEALER connection to the master: created, secured (CURVE when keys are given) and
// connected in the constructor; sends and receives wire frames without ever blocking; keeps
// the times of the last message sent and frame received, for heartbeats and liveness.
#pragma once

#include <chrono>
#include <optional>
#include <string>
#include <vector>

#include <zmq.hpp>

#include "common/transport/curve.h"
#include "common/wire/messages.h"

namespace dca::worker {

using Clock = std::chrono::steady_clock;

class Connection {
 public:
  // Throws std::invalid_argument when ZeroMQ rejects the endpoint (or cannot resolve it).
  Connection(zmq::context_t& context, const std::string& endpoint,
             const std::optional<transport::ClientKeys>& keys);

  // Queues a message for the master until the next Flush, which hands the queue to ZeroMQ:
  // as one batch frame once the master has said it reads them, one frame each before.
  // ZeroMQ keeps what it is handed while the TCP link is down, so a hello flushed before the
  // master binds arrives once it does.
  void Send(wire::Message message);
  void Flush();
  void SetMasterReadsBatches(bool reads) { master_reads_batches_ = reads; }

  // The next message from the master, if one is waiting: its first frame and how many frames
  // it had (the protocol sends exactly one; the caller drops any other).
  struct Received {
    std::string frame;
    int parts = 0;
  };
  std::optional<Received> TryReceive();

  // Lets queued messages (results, bye) out for at most `linger` when the socket closes, which
  // is otherwise immediate (linger 0: a dead master must not hold the worker).
  void SetLinger(std::chrono::milliseconds linger);

  zmq::socket_t& socket() { return socket_; }
  Clock::time_point last_sent() const { return last_sent_; }
  Clock::time_point last_heard() const { return last_heard_; }

 private:
  zmq::socket_t socket_;
  std::vector<wire::Message> outbox_;
  bool master_reads_batches_ = false;
  Clock::time_point last_sent_;
  Clock::time_point last_heard_;  // opening counts: silence is measured from then
};

}  // namespace dca::worker
