#include "worker/runners/game_dir.h"

#include <fcntl.h>
#include <sys/file.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cstring>
#include <stdexcept>

#include <spdlog/spdlog.h>

namespace dca::worker {

namespace fs = std::filesystem;

namespace {

constexpr char kPrefix[] = "dca-rcss-";
constexpr char kLockFile[] = ".lock";
// A directory being made has this name until it is locked; one older than this was left by a
// worker killed in between.
constexpr char kMakingPrefix[] = ".making-dca-rcss-";
constexpr auto kMakingLeftOver = std::chrono::hours(1);

int OpenLock(const fs::path& dir, int flags) {
  return ::open((dir / kLockFile).c_str(), O_RDWR | O_CLOEXEC | O_NOFOLLOW | flags, 0600);
}

}  // namespace

GameDirectory::GameDirectory(const fs::path& work_dir, const std::string& token)
    : path_(fs::absolute(work_dir / (kPrefix + token))) {
  const fs::path making = fs::absolute(work_dir / (kMakingPrefix + token));
  fs::create_directories(making / "conf");
  fs::create_directories(making / "logs");
  lock_fd_ = OpenLock(making, O_CREAT);
  // A file system without locks (rare for a work directory, which is node-local) only costs
  // the sweep: the directory is then never taken for abandoned.
  if (lock_fd_ < 0 || ::flock(lock_fd_, LOCK_EX | LOCK_NB) != 0) {
    spdlog::debug("{}: cannot lock ({}); a sweep will leave it alone", making.string(),
                  std::strerror(errno));
  }
  std::error_code error;
  fs::rename(making, path_, error);
  if (error) {
    fs::remove_all(making, error);
    throw std::runtime_error(path_.string() +
                             ": cannot make the game directory: " + error.message());
  }
}

GameDirectory::~GameDirectory() {
  std::error_code error;
  fs::remove_all(path_, error);
  if (lock_fd_ >= 0) {
    ::close(lock_fd_);
  }
}

int SweepAbandonedGameDirectories(const fs::path& work_dir) {
  int removed = 0;
  std::error_code error;
  for (const fs::directory_entry& entry : fs::directory_iterator(work_dir, error)) {
    const std::string name = entry.path().filename().string();
    std::error_code entry_error;
    if (!entry.is_directory(entry_error) || entry.is_symlink(entry_error)) {
      continue;
    }
    if (name.starts_with(kMakingPrefix)) {
      const auto age = fs::file_time_type::clock::now() - entry.last_write_time(entry_error);
      if (!entry_error && age > kMakingLeftOver) {
        removed += fs::remove_all(entry.path(), entry_error) > 0;
      }
      continue;
    }
    if (!name.starts_with(kPrefix)) {
      continue;
    }
    // No lock file: a directory from a dca before game locks, whose worker has gone too.
    const int fd = OpenLock(entry.path(), 0);
    if (fd >= 0 && ::flock(fd, LOCK_EX | LOCK_NB) != 0) {
      ::close(fd);  // a live game's
      continue;
    }
    fs::remove_all(entry.path(), entry_error);
    if (fd >= 0) {
      ::close(fd);
    }
    if (!entry_error) {
      ++removed;
    }
  }
  if (removed > 0) {
    spdlog::info("removed {} game directories of killed workers from {}", removed,
                 work_dir.string());
  }
  return removed;
}

}  // namespace dca::worker
