// What the tests and the benchmarks share: child processes, scratch directories, whole files
// and free ports.
#pragma once

#include <sys/types.h>

#include <chrono>
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

namespace dca::testing {

struct CommandResult {
  int exit_code = -1;
  std::string out;
  std::string err;
};

// Runs `command` with /bin/sh; stdout and stderr are captured separately.
CommandResult RunCommand(const std::string& command);

// A new directory "<prefix>-XXXXXX" under the system's temporary directory; throws, naming it,
// if it cannot be made.
std::string MakeTempDir(const std::string& prefix);

// A fresh empty directory under the system temp dir, removed by the destructor.
class TempDir {
 public:
  TempDir() : path_(MakeTempDir("dca-test")) {}
  ~TempDir();
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;
  const std::string& path() const { return path_; }
  std::string File(const std::string& name) const { return path_ + "/" + name; }

 private:
  std::string path_;
};

// The whole file; empty if it cannot be read.
std::string ReadFile(const std::string& path);
// Replaces the file's content; throws, naming the file, if it cannot be written.
void WriteFile(const std::string& path, const std::string& text);

// A child process started without a shell, with this process's environment, its stdout and
// stderr appended to `log_file`. The destructor kills it (SIGKILL) if it still runs, so a
// failing test leaves nothing behind.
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
  // Its own CPU seconds and peak RSS, as wait4 reported them once it exited.
  double cpu_seconds() const { return cpu_seconds_; }
  int64_t max_rss_kib() const { return max_rss_kib_; }

 private:
  pid_t pid_ = -1;
  int exit_code_ = -1;
  double cpu_seconds_ = 0;
  int64_t max_rss_kib_ = 0;
  std::string log_file_;
};

// A TCP port on 127.0.0.1 that was free a moment ago.
int FreeTcpPort();

// Polls `predicate` every 20 ms until it holds or `timeout` passes.
bool WaitFor(const std::function<bool()>& predicate, std::chrono::milliseconds timeout);

}  // namespace dca::testing
