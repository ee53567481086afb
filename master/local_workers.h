// The embedded default of one machine: dca-worker processes started by the master, connected
// over loopback, stopped at the end. No worker outlives the master's normal exit.
#pragma once

#include <sys/types.h>
#include <chrono>
#include <filesystem>
#include <string>
#include <vector>

namespace dca {

// The dca-worker binary: $DCA_WORKER_BINARY, else next to this executable (installed), else
// ../worker/ of it (the build tree), else "dca-worker" from PATH.
std::filesystem::path FindWorkerBinary();

class LocalWorkers {
 public:
  LocalWorkers() = default;
  ~LocalWorkers();  // kills what is still running
  LocalWorkers(const LocalWorkers&) = delete;
  LocalWorkers& operator=(const LocalWorkers&) = delete;

  // Starts `count` workers connecting to `endpoint`, each with `slots` slots (0: its default).
  // Extra arguments (e.g. --keys DIR) are passed on. Throws std::runtime_error if one cannot be
  // started.
  void Start(int count, const std::string& endpoint, int slots,
             const std::vector<std::string>& extra_args);
  // Waits up to `grace` for the workers to exit (after the master told them to stop), then
  // kills the rest. Returns how many had to be killed.
  int StopAndWait(std::chrono::milliseconds grace);

 private:
  std::vector<pid_t> pids_;
};

}  // namespace dca
