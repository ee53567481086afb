#include "master/store/run_lock.h"

#include <fcntl.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <climits>
#include <cstring>
#include <sstream>
#include <thread>

#include "master/store/run_store.h"

namespace dca {

namespace {

constexpr std::chrono::milliseconds kRetryEvery{200};
// How long a refusal waits for a new holder's lines: kHolderWrites looks, kHolderWriteEvery apart.
constexpr int kHolderWrites = 50;
constexpr std::chrono::milliseconds kHolderWriteEvery{20};

std::string HostName() {
  char name[HOST_NAME_MAX + 1] = {};
  if (gethostname(name, sizeof(name) - 1) != 0) {
    return "?";
  }
  return name;
}

// The holder's lines, written over whatever an earlier holder left. Best effort: the lock is
// what counts, and a full disk must not keep a master from resuming.
void WriteHolder(int fd) {
  const std::string text = "host " + HostName() + "\npid " + std::to_string(getpid()) + "\nsince " +
                           FormatTimestamp(std::chrono::system_clock::now()) + "\n";
  if (ftruncate(fd, 0) == 0) {
    (void)!pwrite(fd, text.data(), text.size(), 0);
  }
}

// errno values of flock(2) that mean "this file system does not lock", not "someone holds it".
bool LockingUnsupported(int error) {
  return error == ENOLCK || error == EINVAL || error == ENOSYS || error == EOPNOTSUPP;
}

}  // namespace

std::filesystem::path RunLock::LockFileOf(const std::filesystem::path& database) {
  return database.string() + ".lock";
}

std::string RunLock::DescribeHolder(const std::filesystem::path& lock_file) {
  const int fd = ::open(lock_file.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) {
    return "unknown holder";
  }
  char buffer[512];
  const ssize_t n = ::read(fd, buffer, sizeof buffer);
  ::close(fd);
  std::istringstream in(std::string(buffer, n > 0 ? static_cast<size_t>(n) : 0));
  std::string host = "?", pid = "?", since = "?";
  for (std::string key, value; in >> key >> value;) {
    (key == "host" ? host : key == "pid" ? pid : key == "since" ? since : key) = value;
  }
  return "host " + host + ", pid " + pid + ", since " + since;
}

RunLock RunLock::Acquire(const std::filesystem::path& database, std::chrono::milliseconds wait,
                         const std::function<void(const std::string&)>& logged_wait) {
  const std::filesystem::path file = LockFileOf(database);
  // 0600: a user who can open the file can flock it too, and so keep the run's master out.
  const int fd = ::open(file.c_str(), O_RDWR | O_CREAT | O_CLOEXEC | O_NOFOLLOW, 0600);
  if (fd < 0) {
    throw RunLockError(file.string() + ": cannot open the lock file: " + std::strerror(errno));
  }
  // One left readable by an older dca becomes private (best effort: it may be another's file).
  if (struct stat info{}; ::fstat(fd, &info) == 0 && (info.st_mode & 077) != 0) {
    ::fchmod(fd, 0600);
  }
  const auto deadline = std::chrono::steady_clock::now() + wait;
  bool told = false;
  while (::flock(fd, LOCK_EX | LOCK_NB) != 0) {
    const int error = errno;
    if (error == EINTR) {
      continue;
    }
    if (error != EWOULDBLOCK) {
      ::close(fd);
      if (LockingUnsupported(error)) {
        throw RunLockError(
            file.string() + ": this file system cannot lock files (flock: " + std::strerror(error) +
            "), so nothing would keep a second master from writing the same run; put the run "
            "database on a local file system or one with working locks (NFS with lockd, Lustre "
            "mounted with -o flock)");
      }
      throw RunLockError(file.string() + ": cannot lock: " + std::strerror(error));
    }
    std::string holder = DescribeHolder(file);
    // A holder that has just taken the lock writes its lines a moment later: give it that
    // moment, so the refusal can name it.
    for (int i = 0; i < kHolderWrites && holder.find("pid ?") != std::string::npos; ++i) {
      std::this_thread::sleep_for(kHolderWriteEvery);
      holder = DescribeHolder(file);
    }
    if (std::chrono::steady_clock::now() >= deadline) {
      ::close(fd);
      throw RunLockError(
          database.string() + " is in use by another master (" + holder + "; lock file " +
          file.string() +
          "). One master per run: wait for it to stop or stop it (kill -TERM with its pid, on "
          "its host), then run the same command; status, tests and the other queries read the "
          "run meanwhile");
    }
    if (!told && logged_wait) {
      logged_wait(holder);
      told = true;
    }
    std::this_thread::sleep_for(kRetryEvery);
  }
  WriteHolder(fd);
  return RunLock(file, fd);
}

RunLock::RunLock(RunLock&& other) noexcept
    : file_(std::move(other.file_)), fd_(std::exchange(other.fd_, -1)) {}

RunLock& RunLock::operator=(RunLock&& other) noexcept {
  if (this != &other) {
    if (fd_ >= 0) {
      ::close(fd_);
    }
    file_ = std::move(other.file_);
    fd_ = std::exchange(other.fd_, -1);
  }
  return *this;
}

RunLock::~RunLock() {
  if (fd_ >= 0) {
    ::close(fd_);  // closing the only descriptor of the open file lets the lock go
  }
}

}  // namespace dca
