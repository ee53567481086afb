#include "worker/runners/ports.h"

#include <fcntl.h>
#include <netinet/in.h>
#include <sys/file.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <random>
#include <stdexcept>
#include <system_error>
#include <thread>
#include <utility>

namespace dca::worker {

bool UdpPortFree(int port) {
  const int fd = socket(AF_INET, SOCK_DGRAM | SOCK_CLOEXEC, 0);
  if (fd < 0) {
    return false;
  }
  sockaddr_in address{};
  address.sin_family = AF_INET;
  address.sin_addr.s_addr = htonl(INADDR_ANY);
  address.sin_port = htons(static_cast<uint16_t>(port));
  const bool bound = bind(fd, reinterpret_cast<sockaddr*>(&address), sizeof(address)) == 0;
  close(fd);
  return bound;
}

std::optional<PortBlock> PortBlock::TryAcquire(int first, int last,
                                               const std::filesystem::path& lock_dir) {
  std::error_code error;
  std::filesystem::create_directories(lock_dir, error);
  if (!std::filesystem::is_directory(lock_dir)) {
    throw std::runtime_error("cannot create the port lock directory " + lock_dir.string() +
                             (error ? ": " + error.message() : ""));
  }
  const int blocks = (last - first + 1) / 3;
  // Workers that all started at the same block would queue on the same locks; a random start
  // spreads them.
  std::random_device entropy;
  const int start = static_cast<int>(entropy() % static_cast<unsigned>(blocks));
  for (int i = 0; i < blocks; ++i) {
    const int port = first + 3 * ((start + i) % blocks);
    const std::string lock_file = (lock_dir / ("udp-" + std::to_string(port) + ".lock")).string();
    const int fd = open(lock_file.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0666);
    if (fd < 0) {
      throw std::runtime_error("cannot open port lock " + lock_file + ": " + std::strerror(errno));
    }
    // Each open file description locks on its own, so slots of one worker exclude each other
    // as much as separate workers do.
    if (flock(fd, LOCK_EX | LOCK_NB) != 0) {
      close(fd);
      continue;
    }
    if (UdpPortFree(port) && UdpPortFree(port + 1) && UdpPortFree(port + 2)) {
      return PortBlock(port, fd);
    }
    close(fd);
  }
  return std::nullopt;
}

std::optional<PortBlock> PortBlock::Acquire(int first, int last,
                                            const std::filesystem::path& lock_dir,
                                            std::chrono::milliseconds patience) {
  // A lock can outlive its game for a moment: a child that another slot forks holds a copy of
  // every descriptor until it execs. So a full range is tried again for a while.
  const auto deadline = std::chrono::steady_clock::now() + patience;
  while (true) {
    std::optional<PortBlock> block = TryAcquire(first, last, lock_dir);
    if (block || std::chrono::steady_clock::now() >= deadline) {
      return block;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
}

PortBlock::~PortBlock() {
  if (lock_fd_ >= 0) {
    close(lock_fd_);  // releases the lock
  }
}

PortBlock::PortBlock(PortBlock&& other) noexcept
    : port_(other.port_), lock_fd_(std::exchange(other.lock_fd_, -1)) {}

PortBlock& PortBlock::operator=(PortBlock&& other) noexcept {
  if (this != &other) {
    if (lock_fd_ >= 0) {
      close(lock_fd_);
    }
    port_ = other.port_;
    lock_fd_ = std::exchange(other.lock_fd_, -1);
  }
  return *this;
}

}  // namespace dca::worker
