// Three consecutive UDP ports for one game (player port P, trainer P + 1, online coach P + 2,
// the spacing helios-base's start.sh assumes), chosen so that no two games on a machine get the
// same: a block is taken by flock(2) on a file per block in a directory every worker of the
// machine shares, and only if all three ports bind right now. The lock lasts as long as the
// PortBlock; a program outside dca can still take a port before rcssserver binds it, which the
// runner meets by retrying with another block.
#pragma once

#include <chrono>
#include <filesystem>
#include <optional>
#include <string>

namespace dca::worker {

class PortBlock {
 public:
  // The first free block of [first, last] from a starting point drawn at random, or nullopt
  // when every block stayed locked or busy for `patience`. Throws std::runtime_error when
  // lock_dir is unusable.
  static std::optional<PortBlock> Acquire(int first, int last,
                                          const std::filesystem::path& lock_dir,
                                          std::chrono::milliseconds patience);
  ~PortBlock();
  PortBlock(PortBlock&& other) noexcept;
  PortBlock& operator=(PortBlock&& other) noexcept;
  PortBlock(const PortBlock&) = delete;
  PortBlock& operator=(const PortBlock&) = delete;

  int port() const { return port_; }
  int coach_port() const { return port_ + 1; }
  int olcoach_port() const { return port_ + 2; }

 private:
  PortBlock(int port, int lock_fd) : port_(port), lock_fd_(lock_fd) {}
  static std::optional<PortBlock> TryAcquire(int first, int last,
                                             const std::filesystem::path& lock_dir);

  int port_ = 0;
  int lock_fd_ = -1;
};

// True if a UDP socket can bind `port` on all interfaces now (as rcssserver will).
bool UdpPortFree(int port);

}  // namespace dca::worker
