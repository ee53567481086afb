#include "common/process/child_processes.h"

#include <fcntl.h>
#include <sched.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <filesystem>
#include <iterator>
#include <map>
#include <sstream>
#include <string_view>
#include <thread>

namespace dca {

namespace {

using Clock = std::chrono::steady_clock;

// What the child reports through the close-on-exec pipe when it cannot exec.
struct ChildError {
  int stage = 0;  // 1 chdir, 2 setns, 3 exec
  int error = 0;
};

std::string FindProgram(const std::string& program, const std::vector<std::string>& env) {
  if (program.find('/') != std::string::npos) {
    return std::filesystem::absolute(program).string();
  }
  std::string path = "/usr/local/bin:/usr/bin:/bin";
  for (const std::string& entry : env) {
    if (entry.starts_with("PATH=")) {
      path = entry.substr(5);
    }
  }
  std::istringstream dirs(path);
  for (std::string dir; std::getline(dirs, dir, ':');) {
    const std::filesystem::path candidate =
        std::filesystem::path(dir.empty() ? "." : dir) / program;
    if (access(candidate.c_str(), X_OK) == 0) {
      return candidate.string();
    }
  }
  throw SpawnError("cannot run " + program + ": not found on PATH (" + path + ")");
}

std::vector<char*> CStrings(const std::vector<std::string>& strings) {
  std::vector<char*> out;
  for (const std::string& s : strings) {
    out.push_back(const_cast<char*>(s.c_str()));
  }
  out.push_back(nullptr);
  return out;
}

// The slot threads block SIGTERM and SIGINT, and a blocked or ignored signal survives exec:
// without this a team would never see the SIGTERM that ends it.
void ResetSignals() {
  sigset_t none;
  sigemptyset(&none);
  sigprocmask(SIG_SETMASK, &none, nullptr);
  for (int sig = 1; sig < NSIG; ++sig) {
    if (sig != SIGKILL && sig != SIGSTOP) {
      signal(sig, SIG_DFL);
    }
  }
}

[[noreturn]] void ChildFail(int fd, int stage) {
  const ChildError report{stage, errno};
  (void)!write(fd, &report, sizeof(report));
  _exit(127);
}

// Between fork and exec only async-signal-safe calls: everything is prepared by the parent.
[[noreturn]] void RunChild(const SpawnOptions& options, const char* program, char** argv,
                           char** envp, int devnull, const int ns_fds[3], int report,
                           pid_t parent) {
  setpgid(0, 0);
  ResetSignals();
  if (options.die_with_parent) {
    prctl(PR_SET_PDEATHSIG, SIGKILL);
    if (getppid() != parent) {  // the parent died before the call: nobody would signal
      _exit(127);
    }
  }
  dup2(options.stdin_fd >= 0 ? options.stdin_fd : devnull, STDIN_FILENO);
  dup2(options.stdout_fd >= 0 ? options.stdout_fd : devnull, STDOUT_FILENO);
  dup2(options.stderr_fd >= 0 ? options.stderr_fd : devnull, STDERR_FILENO);
  if (options.namespace_holder > 0) {
    const int kinds[3] = {CLONE_NEWUSER, CLONE_NEWNET, CLONE_NEWPID};
    for (int i = 0; i < 3; ++i) {
      if (setns(ns_fds[i], kinds[i]) != 0) {
        ChildFail(report, 2);
      }
    }
    // Entering a PID namespace applies to children only: the command runs in a child, and
    // this process relays its end so that the runner sees the command's exit as its own.
    const pid_t command = fork();
    if (command < 0) {
      ChildFail(report, 2);
    }
    if (command > 0) {
      // This process never execs: without this it would keep, until the command ends, a copy
      // of every descriptor the worker had at the fork (other games' pipes and port locks).
      close_range(3, ~0U, 0);
      signal(SIGTERM, SIG_IGN);  // the group's SIGTERM is for the command; wait for it
      signal(SIGINT, SIG_IGN);
      signal(SIGHUP, SIG_IGN);
      int status = 0;
      while (waitpid(command, &status, 0) < 0 && errno == EINTR) {
      }
      if (WIFSIGNALED(status)) {
        signal(WTERMSIG(status), SIG_DFL);
        kill(getpid(), WTERMSIG(status));
      }
      _exit(WIFEXITED(status) ? WEXITSTATUS(status) : 128);
    }
  }
  if (options.cwd.size() > 0 && chdir(options.cwd.c_str()) != 0) {
    ChildFail(report, 1);
  }
  execve(program, argv, envp);
  ChildFail(report, 3);
}

// A file of /proc, read with read(2): a process that ends while it is read makes the read
// fail (ESRCH), which iostreams would turn into an exception. Empty when unreadable.
std::string ReadProcFile(const std::string& path) {
  const int fd = open(path.c_str(), O_RDONLY | O_CLOEXEC);
  std::string text;
  if (fd < 0) {
    return text;
  }
  char buffer[4096];
  ssize_t got = 0;
  while ((got = read(fd, buffer, sizeof(buffer))) > 0 || (got < 0 && errno == EINTR)) {
    if (got > 0) {
      text.append(buffer, static_cast<size_t>(got));
    }
  }
  close(fd);
  return text;
}

bool ReadStat(pid_t pid, char* state, pid_t* ppid, pid_t* pgrp) {
  const std::string text = ReadProcFile("/proc/" + std::to_string(pid) + "/stat");
  // The command name may hold spaces and parentheses; the fields follow the last ')'.
  const size_t close = text.rfind(')');
  if (close == std::string::npos) {
    return false;
  }
  std::istringstream fields(text.substr(close + 1));
  long parent = 0;
  long group = 0;
  if (!(fields >> *state >> parent >> group)) {
    return false;
  }
  *ppid = static_cast<pid_t>(parent);
  *pgrp = static_cast<pid_t>(group);
  return true;
}

bool HasEnvEntry(pid_t pid, const std::string& marker) {
  const std::string environment = ReadProcFile("/proc/" + std::to_string(pid) + "/environ");
  std::string_view rest = environment;
  while (!rest.empty()) {
    const size_t end = std::min(rest.find('\0'), rest.size());
    if (rest.substr(0, end) == marker) {
      return true;
    }
    rest.remove_prefix(std::min(end + 1, rest.size()));
  }
  return false;
}

struct GameProcess {
  pid_t pid = 0;
  bool zombie = false;  // only listed when this process is its parent
};

// Processes of the game: members of `groups`, carriers of `marker`, and the `known` pids seen
// earlier. Zombies only when they are children here, to be reaped; among them also the
// orphans this process adopted as a subreaper (not in `registry`), which no one else reaps.
std::vector<GameProcess> ScanGameProcesses(const std::set<pid_t>& groups,
                                           const std::set<pid_t>& known, const std::string& marker,
                                           const ChildRegistry* registry = nullptr) {
  std::vector<GameProcess> found;
  const pid_t self = getpid();
  std::error_code error;
  for (const auto& entry : std::filesystem::directory_iterator("/proc", error)) {
    const std::string name = entry.path().filename().string();
    if (name.empty() || name.find_first_not_of("0123456789") != std::string::npos) {
      continue;
    }
    const pid_t pid = static_cast<pid_t>(std::stol(name));
    char state = '?';
    pid_t ppid = 0;
    pid_t pgrp = 0;
    if (pid == self || !ReadStat(pid, &state, &ppid, &pgrp)) {
      continue;
    }
    const bool zombie = state == 'Z';
    if (zombie) {
      const bool adopted = registry != nullptr && !registry->Contains(pid);
      if (ppid == self && (groups.contains(pgrp) || known.contains(pid) || adopted)) {
        found.push_back({pid, true});
      }
    } else if (groups.contains(pgrp) || known.contains(pid) ||
               (!marker.empty() && HasEnvEntry(pid, marker))) {
      found.push_back({pid, false});
    }
  }
  return found;
}

}  // namespace

pid_t Spawn(const SpawnOptions& options) {
  if (options.argv.empty()) {
    throw SpawnError("empty command");
  }
  const std::string program = FindProgram(options.argv[0], options.env);
  std::vector<char*> argv = CStrings(options.argv);
  std::vector<char*> envp = CStrings(options.env);

  int ns_fds[3] = {-1, -1, -1};
  auto close_all = [&](int a, int b, int c) {
    for (int fd : {a, b, c, ns_fds[0], ns_fds[1], ns_fds[2]}) {
      if (fd >= 0) {
        close(fd);
      }
    }
  };
  if (options.namespace_holder > 0) {
    const char* names[3] = {"user", "net", "pid"};
    for (int i = 0; i < 3; ++i) {
      const std::string file =
          "/proc/" + std::to_string(options.namespace_holder) + "/ns/" + names[i];
      ns_fds[i] = open(file.c_str(), O_RDONLY | O_CLOEXEC);
      if (ns_fds[i] < 0) {
        const int error = errno;
        close_all(-1, -1, -1);
        throw SpawnError("cannot open " + file + ": " + std::strerror(error));
      }
    }
  }
  const int devnull = open("/dev/null", O_RDWR | O_CLOEXEC);
  int report[2];
  if (devnull < 0 || pipe2(report, O_CLOEXEC) != 0) {
    const int error = errno;
    close_all(devnull, -1, -1);
    throw SpawnError(std::string("cannot prepare the child: ") + std::strerror(error));
  }

  const pid_t parent = getpid();
  const pid_t pid = options.registry ? options.registry->Fork([] { return fork(); }) : fork();
  if (pid < 0) {
    const int error = errno;
    close_all(devnull, report[0], report[1]);
    throw SpawnError(std::string("fork: ") + std::strerror(error));
  }
  if (pid == 0) {
    RunChild(options, program.c_str(), argv.data(), envp.data(), devnull, ns_fds, report[1],
             parent);
  }
  setpgid(pid, pid);  // also here, so the group exists before anyone signals it
  close(report[1]);
  ChildError error;
  ssize_t got = 0;
  do {
    got = read(report[0], &error, sizeof(error));
  } while (got < 0 && errno == EINTR);
  close_all(devnull, report[0], -1);
  if (got == static_cast<ssize_t>(sizeof(error))) {
    int status = 0;
    waitpid(pid, &status, 0);
    if (options.registry) {
      options.registry->Remove(pid);
    }
    const std::string stage = error.stage == 1 ? "cannot enter its directory " + options.cwd + ": "
                              : error.stage == 2 ? "cannot enter the game's namespaces: "
                                                 : "cannot execute it: ";
    throw SpawnError("cannot run " + options.argv[0] + ": " + stage + std::strerror(error.error));
  }
  return pid;
}

std::string DescribeStatus(int status) {
  if (WIFEXITED(status)) {
    return "exited with code " + std::to_string(WEXITSTATUS(status));
  }
  if (WIFSIGNALED(status)) {
    const int sig = WTERMSIG(status);
    const char* name = strsignal(sig);
    return "killed by signal " + std::to_string(sig) + " (" + (name ? name : "?") + ")";
  }
  return "ended with status " + std::to_string(status);
}

std::string GameMarker(const std::string& token) {
  return "DCA_GAME=" + token;
}

std::vector<pid_t> FindGameProcesses(const std::set<pid_t>& groups, const std::string& marker) {
  std::vector<pid_t> found;
  for (const GameProcess& p : ScanGameProcesses(groups, {}, marker)) {
    if (!p.zombie) {
      found.push_back(p.pid);
    }
  }
  return found;
}

int EndGameProcesses(const std::set<pid_t>& groups, const std::set<pid_t>& children,
                     const std::set<pid_t>& seen, const std::string& marker,
                     std::chrono::milliseconds grace, ChildRegistry* registry) {
  std::set<pid_t> known = seen;
  // Every process found alive is remembered: killed, it may be a zombie without its
  // environment, in a group of its own, and still needs reaping.
  auto scan = [&] {
    const std::vector<GameProcess> found = ScanGameProcesses(groups, known, marker, registry);
    for (const GameProcess& p : found) {
      known.insert(p.pid);
    }
    return found;
  };
  auto signal_all = [&](int sig) {
    for (pid_t group : groups) {
      kill(-group, sig);
    }
    for (const GameProcess& p : scan()) {
      if (!p.zombie) {
        kill(p.pid, sig);
      }
    }
  };
  // Done when nothing of the game runs: then its zombies that are children here, the group
  // leaders among them, are reaped. Leaders are reaped last, so no group id can be reused by
  // another process while the groups are still being signalled.
  auto wait_until = [&](Clock::time_point deadline) {
    while (true) {
      const std::vector<GameProcess> found = scan();
      const bool running =
          std::any_of(found.begin(), found.end(), [](const GameProcess& p) { return !p.zombie; });
      bool children_running = false;
      for (pid_t child : children) {
        siginfo_t info{};
        children_running |=
            waitid(P_PID, static_cast<id_t>(child), &info, WEXITED | WNOHANG | WNOWAIT) == 0 &&
            info.si_pid == 0;
      }
      if (!running && !children_running) {
        for (const GameProcess& p : found) {
          waitpid(p.pid, nullptr, WNOHANG);
        }
        for (pid_t child : children) {
          // Reaped here or just above (a zombie the scan found): gone either way, so out of the
          // registry too, which would otherwise keep its pid for the worker's whole life.
          waitpid(child, nullptr, WNOHANG);
          if (registry) {
            registry->Remove(child);
          }
        }
        return true;
      }
      if (Clock::now() >= deadline) {
        return false;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
  };
  signal_all(SIGTERM);
  if (wait_until(Clock::now() + grace)) {
    return 0;
  }
  int killed = 0;
  // A process can fork while it is being killed; a few rounds catch its children too.
  for (int round = 0; round < 50; ++round) {
    const std::vector<GameProcess> found = scan();
    killed += static_cast<int>(
        std::count_if(found.begin(), found.end(), [](const GameProcess& p) { return !p.zombie; }));
    signal_all(SIGKILL);
    if (wait_until(Clock::now() + std::chrono::milliseconds(100))) {
      break;
    }
  }
  return killed;
}

std::optional<int> PeekExit(pid_t child) {
  siginfo_t info{};
  if (waitid(P_PID, static_cast<id_t>(child), &info, WEXITED | WNOHANG | WNOWAIT) != 0 ||
      info.si_pid == 0) {
    return std::nullopt;
  }
  // Rebuilt as a wait status, so DescribeStatus and the W* macros read it.
  if (info.si_code == CLD_EXITED) {
    return (info.si_status & 0xff) << 8;
  }
  return info.si_status & 0x7f;
}

pid_t ChildRegistry::Fork(const std::function<pid_t()>& fork) {
  std::lock_guard lock(mutex_);
  const pid_t pid = fork();
  if (pid > 0) {
    children_.insert(pid);
  }
  return pid;
}

void ChildRegistry::Remove(pid_t pid) {
  std::lock_guard lock(mutex_);
  children_.erase(pid);
}

bool ChildRegistry::Contains(pid_t pid) const {
  std::lock_guard lock(mutex_);
  return children_.contains(pid);
}

bool GroupHoldsUdpPorts(pid_t group, const std::vector<int>& ports) {
  // Sockets on the ports, from the tables of the leader's network namespace.
  std::map<int, std::set<std::string>> inodes;
  for (const char* table : {"udp", "udp6"}) {
    std::istringstream in(ReadProcFile("/proc/" + std::to_string(group) + "/net/" + table));
    std::string line;
    std::getline(in, line);  // the header
    while (std::getline(in, line)) {
      std::istringstream fields(line);
      std::vector<std::string> f{std::istream_iterator<std::string>(fields),
                                 std::istream_iterator<std::string>()};
      if (f.size() < 10) {
        continue;
      }
      const size_t colon = f[1].rfind(':');
      const int port = static_cast<int>(std::stoul(f[1].substr(colon + 1), nullptr, 16));
      if (std::find(ports.begin(), ports.end(), port) != ports.end()) {
        inodes[port].insert("socket:[" + f[9] + "]");
      }
    }
  }
  if (inodes.size() < ports.size()) {
    return false;
  }
  std::set<int> held;
  for (const GameProcess& p : ScanGameProcesses({group}, {}, "")) {
    std::error_code error;
    const std::string fd_dir = "/proc/" + std::to_string(p.pid) + "/fd";
    for (const auto& fd : std::filesystem::directory_iterator(fd_dir, error)) {
      std::error_code link_error;
      const std::string target = std::filesystem::read_symlink(fd.path(), link_error).string();
      for (const auto& [port, sockets] : inodes) {
        if (sockets.contains(target)) {
          held.insert(port);
        }
      }
    }
  }
  return held.size() == ports.size();
}

void BecomeSubreaper() {
  prctl(PR_SET_CHILD_SUBREAPER, 1, 0, 0, 0);
}

}  // namespace dca
