// ZeroMQ calls fail with EINTR when a signal arrives during them; SIGTERM is expected here and
// handled by the session loop, so such a call is simply made again.
#pragma once

#include <cerrno>

#include <zmq.hpp>

namespace dca::worker {

template <typename Call>
auto RetryOnSignal(Call call) {
  while (true) {
    try {
      return call();
    } catch (const zmq::error_t& e) {
      if (e.num() != EINTR) {
        throw;
      }
    }
  }
}

}  // namespace dca::worker
