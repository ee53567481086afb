#include "tests/worker/fake_master.h"

#include <algorithm>
#include <stdexcept>

namespace dca::testing {

namespace {

using Clock = std::chrono::steady_clock;
using std::chrono::milliseconds;

constexpr milliseconds kBeat{50};

}  // namespace

FakeMaster::FakeMaster(int port) : router_(context_, zmq::socket_type::router) {
  router_.set(zmq::sockopt::linger, 0);
  router_.bind("tcp://127.0.0.1:" + (port == 0 ? std::string("*") : std::to_string(port)));
  endpoint_ = router_.get(zmq::sockopt::last_endpoint);
}

int FakeMaster::FreePort() {
  FakeMaster probe;
  const std::string& endpoint = probe.endpoint();
  return std::stoi(endpoint.substr(endpoint.rfind(':') + 1));
}

std::optional<FromWorker> FakeMaster::Receive(milliseconds timeout) {
  const auto deadline = Clock::now() + timeout;
  while (true) {
    if (!batched_.empty()) {
      FromWorker next = std::move(batched_.front());
      batched_.pop_front();
      return next;
    }
    const auto now = Clock::now();
    if (now - last_beat_ >= kBeat) {
      for (const std::string& id : alive_) {
        Send(id, wire::Heartbeat{});
      }
      last_beat_ = now;
    }
    zmq::message_t id;
    if (router_.recv(id, zmq::recv_flags::dontwait)) {
      zmq::message_t frame;
      (void)router_.recv(frame, zmq::recv_flags::none);
      // Decoding checks that the worker speaks the protocol: a WireError fails the test.
      const std::vector<wire::Message> messages = wire::DecodeFrame(frame.to_string_view());
      largest_frame_ = std::max(largest_frame_, messages.size());
      for (const wire::Message& message : messages) {
        batched_.push_back(FromWorker{id.to_string(), message});
      }
      continue;
    }
    if (now >= deadline) {
      return std::nullopt;
    }
    std::vector<zmq_pollitem_t> items{{router_.handle(), 0, ZMQ_POLLIN, 0}};
    const auto wait = std::min(std::chrono::ceil<milliseconds>(deadline - now), kBeat);
    zmq::poll(items, wait);
  }
}

FromWorker FakeMaster::Expect(std::string_view type, milliseconds timeout) {
  const auto deadline = Clock::now() + timeout;
  while (true) {
    const auto left = std::chrono::ceil<milliseconds>(deadline - Clock::now());
    std::optional<FromWorker> got = Receive(std::max(left, milliseconds(0)));
    if (!got) {
      throw std::runtime_error("no " + std::string(type) + " from the worker within " +
                               std::to_string(timeout.count()) + " ms");
    }
    const std::string_view got_type = wire::TypeName(got->message);
    if (got_type == type) {
      return *got;
    }
    if (got_type != "heartbeat") {
      throw std::runtime_error("expected " + std::string(type) + ", got " +
                               wire::Encode(got->message));
    }
  }
}

void FakeMaster::Send(const std::string& id, const wire::Message& message) {
  SendFrames(id, {wire::Encode(message)});
}

void FakeMaster::SendBatch(const std::string& id, const std::vector<wire::Message>& messages) {
  SendFrames(id, {wire::EncodeFrame(messages)});
}

void FakeMaster::SendFrames(const std::string& id, const std::vector<std::string>& frames) {
  router_.send(zmq::buffer(id), zmq::send_flags::sndmore);
  for (size_t i = 0; i < frames.size(); ++i) {
    router_.send(zmq::buffer(frames[i]),
                 i + 1 < frames.size() ? zmq::send_flags::sndmore : zmq::send_flags::none);
  }
}

}  // namespace dca::testing
