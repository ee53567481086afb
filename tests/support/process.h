// Runs a command line to completion for tests, capturing its exit code and output.
#pragma once

#include <functional>
#include <string>

namespace dca::testing {

struct CommandResult {
  int exit_code = -1;
  std::string out;
  std::string err;
};

// Runs `command` with /bin/sh; stdout and stderr are captured separately.
CommandResult RunCommand(const std::string& command);

// A fresh empty directory under the system temp dir, removed by the destructor.
class TempDir {
 public:
  TempDir();
  ~TempDir();
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;
  const std::string& path() const { return path_; }
  std::string File(const std::string& name) const { return path_ + "/" + name; }

 private:
  std::string path_;
};

std::string ReadFile(const std::string& path);
void WriteFile(const std::string& path, const std::string& text);

}  // namespace dca::testing

#include <sys/types.h>

#include <chrono>
#include <vector>

namespace dca::testing {

// A child process started without a shell, its stdout and stderr going to `log_file`. The
// destructor kills it (SIGKILL) if it still runs, so a failing test leaves nothing behind.
class ChildProcess {
 public:
  ChildProcess(const std::vector<std::string>& args, const std::string& log_file);
  ~ChildProcess();
  ChildProcess(const ChildProcess&) = delete;
  ChildProcess& operator=(const ChildProcess&) = delete;

  pid_t pid() const { return pid_; }
  void Signal(int signal) const;
  // The exit code (128 + signal if killed), or -1 if it did not exit within `timeout`.
  int Wait(std::chrono::milliseconds timeout);
  bool Running();
  // What it has written to its log file so far.
  std::string Log() const { return ReadFile(log_file_); }

 private:
  pid_t pid_ = -1;
  int exit_code_ = -1;
  std::string log_file_;
};

// A TCP port on 127.0.0.1 that was free a moment ago.
int FreeTcpPort();

// Polls `predicate` every 20 ms until it holds or `timeout` passes.
bool WaitFor(const std::function<bool()>& predicate, std::chrono::milliseconds timeout);

}  // namespace dca::testing
