// The master's side of the protocol for worker tests: a ROUTER socket on loopback that the
// test drives message by message. Every receive has a timeout, so a test fails, never hangs.
#pragma once

#include <chrono>
#include <deque>
#include <optional>
#include <set>
#include <string>
#include <vector>

#include <zmq.hpp>

#include "common/wire/messages.h"

namespace dca::testing {

struct FromWorker {
  std::string id;  // routing id: one per connection
  wire::Message message;
};

class FakeMaster {
 public:
  // Binds tcp://127.0.0.1 on `port`, or on an ephemeral port when 0.
  explicit FakeMaster(int port = 0);

  const std::string& endpoint() const { return endpoint_; }

  // The next message (of any type; a batch frame gives its messages in turn), or nullopt after
  // `timeout`. While it waits, it sends a heartbeat every 50 ms to the connections KeepAlive
  // named, as a live master would.
  std::optional<FromWorker> Receive(std::chrono::milliseconds timeout);
  // The next message of `type`, skipping heartbeats; throws std::runtime_error on timeout or on
  // any other type.
  FromWorker Expect(std::string_view type, std::chrono::milliseconds timeout);

  void Send(const std::string& id, const wire::Message& message);
  void SendBatch(const std::string& id, const std::vector<wire::Message>& messages);
  void SendFrames(const std::string& id, const std::vector<std::string>& frames);

  void KeepAlive(const std::string& id) { alive_.insert(id); }
  void StopKeepingAlive() { alive_.clear(); }

  // The most messages one frame from a worker has held so far.
  size_t LargestFrame() const { return largest_frame_; }

  // A port nobody listens on (bound and released), for a worker that starts first.
  static int FreePort();

 private:
  zmq::context_t context_;
  zmq::socket_t router_;
  std::string endpoint_;
  std::set<std::string> alive_;
  std::deque<FromWorker> batched_;  // messages of the last frame not returned yet
  size_t largest_frame_ = 0;
  std::chrono::steady_clock::time_point last_beat_;
};

}  // namespace dca::testing
