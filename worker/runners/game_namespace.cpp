#include "worker/runners/game_namespace.h"

#include <fcntl.h>
#include <net/if.h>
#include <sched.h>
#include <signal.h>
#include <sys/ioctl.h>
#include <sys/prctl.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <stdexcept>
#include <string>

namespace dca::worker {

namespace {

struct Report {
  int stage = 0;  // 0 ready (value: the holder's pid), else the step that failed
  int value = 0;  // errno when a step failed
};

const char* StageName(int stage) {
  switch (stage) {
    case 1:
      return "unshare(user, net, pid)";
    case 2:
      return "writing the uid/gid maps";
    case 3:
      return "bringing up loopback";
    default:
      return "fork";
  }
}

bool WriteFile(const char* path, const char* text) {
  const int fd = open(path, O_WRONLY | O_CLOEXEC);
  if (fd < 0) {
    return false;
  }
  const size_t length = std::strlen(text);
  const bool ok = write(fd, text, length) == static_cast<ssize_t>(length);
  close(fd);
  return ok;
}

bool LoopbackUp() {
  const int fd = socket(AF_INET, SOCK_DGRAM | SOCK_CLOEXEC, 0);
  if (fd < 0) {
    return false;
  }
  ifreq request{};
  std::strncpy(request.ifr_name, "lo", IFNAMSIZ - 1);
  bool ok = ioctl(fd, SIOCGIFFLAGS, &request) == 0;
  request.ifr_flags = static_cast<short>(request.ifr_flags | IFF_UP | IFF_RUNNING);
  ok = ok && ioctl(fd, SIOCSIFFLAGS, &request) == 0;
  close(fd);
  return ok;
}

[[noreturn]] void Fail(int fd, int stage) {
  const Report report{stage, errno};
  (void)!write(fd, &report, sizeof(report));
  _exit(1);
}

// Runs in the forked child: only async-signal-safe calls, with strings made before the fork.
[[noreturn]] void MakeNamespaces(int fd, const char* uid_map, const char* gid_map, pid_t worker) {
  // A worker killed with SIGKILL takes this process with it, and this one the namespace's
  // init, whose death makes the kernel kill every process of the game.
  prctl(PR_SET_PDEATHSIG, SIGKILL);
  if (getppid() != worker) {
    _exit(1);  // the worker died before the line above
  }
  // These processes never exec: keep no copy of the worker's descriptors (other games' pipes
  // and port locks), only the report pipe, as descriptor 3.
  if (fd != 3) {
    dup2(fd, 3);
    fd = 3;
  }
  close_range(4, ~0U, 0);
  sigset_t none;
  sigemptyset(&none);
  sigprocmask(SIG_SETMASK, &none, nullptr);
  if (unshare(CLONE_NEWUSER | CLONE_NEWNET | CLONE_NEWPID) != 0) {
    Fail(fd, 1);
  }
  if (!WriteFile("/proc/self/setgroups", "deny") || !WriteFile("/proc/self/uid_map", uid_map) ||
      !WriteFile("/proc/self/gid_map", gid_map)) {
    Fail(fd, 2);
  }
  if (!LoopbackUp()) {
    Fail(fd, 3);
  }
  const pid_t holder = fork();  // the first process of the new PID namespace
  if (holder < 0) {
    Fail(fd, 4);
  }
  if (holder == 0) {
    prctl(PR_SET_PDEATHSIG, SIGKILL);
    close(fd);
    // As the namespace's init it inherits orphans: reap them, else wait.
    while (true) {
      if (waitpid(-1, nullptr, 0) < 0) {
        sleep(1);
      }
    }
  }
  const Report ready{0, holder};
  (void)!write(fd, &ready, sizeof(ready));
  close(fd);
  signal(SIGTERM, SIG_IGN);
  signal(SIGINT, SIG_IGN);
  while (waitpid(holder, nullptr, 0) < 0 && errno == EINTR) {
  }
  _exit(0);
}

}  // namespace

std::unique_ptr<GameNamespace> GameNamespace::Create(ChildRegistry* registry) {
  // Root inside maps to this process's own ids outside: files the game writes stay ours.
  const std::string uid_map = "0 " + std::to_string(geteuid()) + " 1\n";
  const std::string gid_map = "0 " + std::to_string(getegid()) + " 1\n";
  const pid_t worker = getpid();
  int pipe_fds[2];
  if (pipe2(pipe_fds, O_CLOEXEC) != 0) {
    throw std::runtime_error(std::string("pipe: ") + std::strerror(errno));
  }
  const pid_t middle = registry ? registry->Fork([] { return fork(); }) : fork();
  if (middle < 0) {
    const int error = errno;
    close(pipe_fds[0]);
    close(pipe_fds[1]);
    throw std::runtime_error(std::string("fork: ") + std::strerror(error));
  }
  if (middle == 0) {
    close(pipe_fds[0]);
    MakeNamespaces(pipe_fds[1], uid_map.c_str(), gid_map.c_str(), worker);
  }
  close(pipe_fds[1]);
  Report report{-1, 0};
  ssize_t got = 0;
  do {
    got = read(pipe_fds[0], &report, sizeof(report));
  } while (got < 0 && errno == EINTR);
  close(pipe_fds[0]);
  if (got != static_cast<ssize_t>(sizeof(report)) || report.stage != 0) {
    waitpid(middle, nullptr, 0);
    if (registry) {
      registry->Remove(middle);
    }
    throw std::runtime_error(
        std::string("cannot make the game's namespaces: ") + StageName(report.stage) +
        " failed: " + (report.stage > 0 ? std::strerror(report.value) : "no report"));
  }
  return std::unique_ptr<GameNamespace>(new GameNamespace(middle, report.value, registry));
}

GameNamespace::~GameNamespace() {
  kill(holder_, SIGKILL);  // the kernel then kills every process of the namespace
  while (waitpid(middle_, nullptr, 0) < 0 && errno == EINTR) {
  }
  if (registry_) {
    registry_->Remove(middle_);
  }
}

}  // namespace dca::worker
