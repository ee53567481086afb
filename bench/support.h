// What the benchmarks share beyond tests/support/process.h (child processes, files, ports):
// /proc samples of a running process, percentiles, and the tidy table / CSV / JSON they print.
#pragma once

#include <sys/types.h>

#include <chrono>
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "tests/support/process.h"

namespace dca::bench {

using Clock = std::chrono::steady_clock;

double Seconds(Clock::duration d);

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

// The q-quantile (0..1) of `values` by nearest rank; 0 when empty.
double Quantile(std::vector<double> values, double q);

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

// What --csv and --json ask for: `text`, or `json` indented with a final newline, written to
// `path`; nothing when `path` is empty (the option was not given).
void WriteIfAsked(const std::string& path, const std::string& text);
void WriteJsonIfAsked(const std::string& path, const nlohmann::json& json);

// A benchmark's main: runs `run` and turns an exception into "error: ..." and exit code 1.
int GuardedMain(int (*run)(int, char**), int argc, char** argv);

// Runs `work` on `threads` threads at once, this one among them, and returns when all are done.
void OnThreads(int threads, const std::function<void()>& work);

}  // namespace dca::bench
