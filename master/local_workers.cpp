#include "master/local_workers.h"

#include <signal.h>
#include <sys/prctl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <stdexcept>
#include <thread>

#include <spdlog/spdlog.h>

namespace dca {

std::filesystem::path FindWorkerBinary() {
  if (const char* configured = std::getenv("DCA_WORKER_BINARY")) {
    return configured;
  }
  std::error_code error;
  const std::filesystem::path self = std::filesystem::read_symlink("/proc/self/exe", error);
  if (!error) {
    for (const std::filesystem::path& candidate :
         {self.parent_path() / "dca-worker", self.parent_path() / ".." / "worker" / "dca-worker"}) {
      if (std::filesystem::exists(candidate, error)) {
        return candidate;
      }
    }
  }
  return "dca-worker";
}

LocalWorkers::~LocalWorkers() {
  StopAndWait(std::chrono::milliseconds(0));
}

void LocalWorkers::Start(int count, const std::string& endpoint, int slots,
                         const std::vector<std::string>& extra_args) {
  const std::string binary = FindWorkerBinary().string();
  for (int i = 0; i < count; ++i) {
    std::vector<std::string> args = {binary, "--connect", endpoint, "--name",
                                     "local-" + std::to_string(i + 1)};
    if (slots > 0) {
      args.insert(args.end(), {"--slots", std::to_string(slots)});
    }
    args.insert(args.end(), extra_args.begin(), extra_args.end());
    std::vector<char*> argv;
    for (std::string& a : args) {
      argv.push_back(a.data());
    }
    argv.push_back(nullptr);
    const pid_t parent = getpid();
    const pid_t pid = fork();
    if (pid < 0) {
      throw std::runtime_error(std::string("cannot start a local worker: fork: ") +
                               std::strerror(errno));
    }
    if (pid == 0) {
      // A local worker must not outlive a master killed with SIGKILL: it would reconnect to a
      // port nobody listens on forever. The kernel sends it SIGTERM when the master dies.
      prctl(PR_SET_PDEATHSIG, SIGTERM);
      if (getppid() != parent) {
        _exit(1);
      }
      // Only async-signal-safe calls between fork and exec: the master has threads.
      execvp(argv[0], argv.data());
      constexpr char kMessage[] = "cannot start a local worker (set DCA_WORKER_BINARY)\n";
      (void)!write(2, kMessage, sizeof kMessage - 1);
      _exit(127);
    }
    pids_.push_back(pid);
  }
  spdlog::info("started {} local workers ({})", count, binary);
}

int LocalWorkers::StopAndWait(std::chrono::milliseconds grace) {
  const auto deadline = std::chrono::steady_clock::now() + grace;
  std::vector<pid_t> running;
  for (pid_t pid : pids_) {
    int status = 0;
    while (waitpid(pid, &status, WNOHANG) == 0) {
      if (std::chrono::steady_clock::now() >= deadline) {
        running.push_back(pid);
        break;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
  }
  for (pid_t pid : running) {
    kill(pid, SIGKILL);
    int status = 0;
    waitpid(pid, &status, 0);
  }
  pids_.clear();
  return static_cast<int>(running.size());
}

}  // namespace dca
