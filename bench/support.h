// What the benchmarks share: child processes with their resource usage, /proc samples of a
// running process, percentiles, and the tidy table / CSV / JSON every benchmark prints.
#pragma once

#include <sys/types.h>

#include <chrono>
#include <cstdint>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

namespace dca::bench {

using Clock = std::chrono::steady_clock;

double Seconds(Clock::duration d);

// A child started without a shell; stdout and stderr go to `log_file`. The destructor kills it
// (SIGKILL) if it is still running, so an aborted benchmark leaves nothing behind.
class Child {
 public:
  Child(const std::vector<std::string>& args, const std::string& log_file,
        const std::vector<std::string>& extra_env = {});
  ~Child();
  Child(const Child&) = delete;
  Child& operator=(const Child&) = delete;

  pid_t pid() const { return pid_; }
  void Signal(int signal) const;
  bool Running();
  // Waits for the exit and returns the exit code (128 + signal); -1 on timeout.
  int Wait(std::chrono::milliseconds timeout);
  // The child's own CPU time and peak RSS as wait4 reported them (valid after Wait).
  double cpu_seconds() const { return cpu_seconds_; }
  int64_t max_rss_kib() const { return max_rss_kib_; }

 private:
  pid_t pid_ = -1;
  int exit_code_ = -1;
  double cpu_seconds_ = 0;
  int64_t max_rss_kib_ = 0;
};

// A process's CPU time so far (utime + stime of /proc/PID/stat) and resident memory (VmRSS of
// /proc/PID/status). Zero when the process is gone.
struct ProcSample {
  double cpu_seconds = 0;
  int64_t rss_kib = 0;
};
ProcSample SampleProcess(pid_t pid);

// Seconds the process's threads (all of them) have spent runnable but waiting for a CPU, from
// /proc/PID/task/*/schedstat. On a shared machine this, not the work, can set the latency.
double RunQueueWaitSeconds(pid_t pid);

// This process's own CPU seconds (user + system) and peak RSS.
double SelfCpuSeconds();
int64_t SelfMaxRssKib();

// A TCP port on 127.0.0.1 that was free a moment ago.
int FreeTcpPort();

// The q-quantile (0..1) of `values` by nearest rank; 0 when empty.
double Quantile(std::vector<double> values, double q);

// A new directory "dca-bench-XXXXXX" under the system's temporary directory; throws if it
// cannot be made.
std::string NewScratchDir();

std::string ReadText(const std::string& path);
void WriteText(const std::string& path, const std::string& text);
// Machine facts for the report: nproc, load average, CPU model.
nlohmann::json MachineFacts();

// A table of rows printed with aligned columns, and exported exactly as CSV or JSON.
class Table {
 public:
  explicit Table(std::vector<std::string> columns) : columns_(std::move(columns)) {}
  // Throws std::logic_error for a row with another number of cells than there are columns.
  void Add(std::vector<std::string> row);
  std::string Text() const;
  std::string Csv() const;
  nlohmann::json Json() const;

 private:
  std::vector<std::string> columns_;
  std::vector<std::vector<std::string>> rows_;
};

std::string Fixed(double value, int decimals);

// A benchmark's main: runs `run` and turns an exception into "error: ..." and exit code 1.
int GuardedMain(int (*run)(int, char**), int argc, char** argv);

}  // namespace dca::bench
