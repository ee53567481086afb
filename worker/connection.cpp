#include "worker/connection.h"

#include <stdexcept>

#include <spdlog/spdlog.h>

#include "worker/eintr.h"

namespace dca::worker {

Connection::Connection(zmq::context_t& context, const std::string& endpoint,
                       const std::optional<transport::ClientKeys>& keys)
    : socket_(context, zmq::socket_type::dealer),
      last_sent_(Clock::now()),
      last_heard_(Clock::now()) {
  socket_.set(zmq::sockopt::linger, 0);
  // Never block and never drop: the worker's own messages are few (about one per job).
  socket_.set(zmq::sockopt::sndhwm, 0);
  if (keys) {
    transport::MakeCurveClient(socket_, *keys);
  }
  try {
    socket_.connect(endpoint);
  } catch (const zmq::error_t& e) {
    throw std::invalid_argument("--connect " + endpoint + ": " + e.what());
  }
}

void Connection::Send(wire::Message message) {
  outbox_.push_back(std::move(message));
  last_sent_ = Clock::now();
}

void Connection::Flush() {
  for (const std::string& frame : wire::EncodeFrames(outbox_, master_reads_batches_)) {
    const zmq::send_result_t sent =
        RetryOnSignal([&] { return socket_.send(zmq::buffer(frame), zmq::send_flags::dontwait); });
    if (!sent) {
      // Only possible if the queue were bounded; the frame is lost to this connection, and an
      // unacknowledged result is resent on the next one.
      spdlog::warn("could not queue a frame of {} bytes for the master", frame.size());
    }
  }
  outbox_.clear();
}

std::optional<Connection::Received> Connection::TryReceive() {
  zmq::message_t part;
  const zmq::recv_result_t received =
      RetryOnSignal([&] { return socket_.recv(part, zmq::recv_flags::dontwait); });
  if (!received) {
    return std::nullopt;
  }
  last_heard_ = Clock::now();
  Received message{part.to_string(), 1};
  while (part.more()) {
    // ZeroMQ delivers all parts of a message at once, so this does not wait.
    (void)RetryOnSignal([&] { return socket_.recv(part, zmq::recv_flags::none); });
    ++message.parts;
  }
  return message;
}

void Connection::SetLinger(std::chrono::milliseconds linger) {
  socket_.set(zmq::sockopt::linger, static_cast<int>(linger.count()));
}

}  // namespace dca::worker
