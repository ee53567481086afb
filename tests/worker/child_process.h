// A child process for tests: started with fork/exec, its stderr kept in a file, killed (SIGKILL)
// by the destructor if it still runs, so no test leaves one behind.
#pragma once

#include <sys/types.h>

#include <chrono>
#include <optional>
#include <string>
#include <vector>

namespace dca::testing {

class ChildProcess {
 public:
  // Runs `program` with `args`; stdout and stderr go to `log_file`.
  ChildProcess(const std::string& program, const std::vector<std::string>& args,
               const std::string& log_file);
  ~ChildProcess();
  ChildProcess(const ChildProcess&) = delete;
  ChildProcess& operator=(const ChildProcess&) = delete;

  pid_t pid() const { return pid_; }
  void Signal(int signal) const;
  // The exit code (128 + signal if killed) once it exits, or nullopt after `timeout`.
  std::optional<int> Wait(std::chrono::milliseconds timeout);
  bool Running();
  std::string Log() const;

 private:
  pid_t pid_ = -1;
  std::optional<int> exit_code_;
  std::string log_file_;
};

}  // namespace dca::testing
