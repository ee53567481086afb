// One writer per run database: an exclusive flock(2) on DB.lock beside it, taken before the
// store writes anything and held until the process ends, so a kill -9 releases it too. The file
// says who holds it (host, pid, since when), for the error a second writer gets.
#pragma once

#include <chrono>
#include <filesystem>
#include <functional>
#include <stdexcept>
#include <string>

#include "master/store/run_store.h"

namespace dca {

// Another process holds the lock, or the file system cannot lock: what() says who or why, and
// what to do.
class RunLockError : public StoreError {
 public:
  using StoreError::StoreError;
};

class RunLock {
 public:
  // The lock file of `database`: DATABASE.lock.
  static std::filesystem::path LockFileOf(const std::filesystem::path& database);

  // Takes the lock of `database`, waiting up to `wait` for a holder to let go (0: not at all).
  // `logged_wait` is called once if it has to wait, with the holder's description. Throws
  // RunLockError when the lock stays taken or cannot work on this file system.
  static RunLock Acquire(const std::filesystem::path& database, std::chrono::milliseconds wait,
                         const std::function<void(const std::string&)>& logged_wait = {});

  RunLock(RunLock&& other) noexcept;
  RunLock& operator=(RunLock&& other) noexcept;
  RunLock(const RunLock&) = delete;
  RunLock& operator=(const RunLock&) = delete;
  ~RunLock();  // lets go; the file stays, for the next holder

  // What the lock file says of its holder now: "host node3, pid 1234, since 2026-...".
  static std::string DescribeHolder(const std::filesystem::path& lock_file);

 private:
  RunLock(std::filesystem::path file, int fd) : file_(std::move(file)), fd_(fd) {}

  std::filesystem::path file_;
  int fd_ = -1;
};

}  // namespace dca
