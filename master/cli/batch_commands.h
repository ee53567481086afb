// The batch subcommands of dca-master (docs/evaluation.md): evaluate (variants x opponents on
// the workers), table (print a batch's or a tournament's tables, read-only) and tournament (a
// round robin among the opponents, with opponent weights by points and by Nash averaging).
#pragma once

#include <atomic>
#include <chrono>
#include <functional>
#include <iostream>
#include <ostream>
#include <string>

#include <CLI/CLI.hpp>

namespace dca {

struct BatchContext {
  const std::atomic<bool>* stop = nullptr;      // set by SIGINT/SIGTERM once handlers are in
  const std::atomic<int>* reloads = nullptr;    // counts SIGHUPs once handlers are in
  std::function<void()> install_stop_handlers;  // called before the first game
  std::string command_line;                     // for the "resume with" hint
  std::ostream* out = &std::cout;
  std::ostream* err = &std::cerr;
};

// Registers the subcommands on `app`; parsing one sets `action` to run it. The action returns
// the exit code, having printed any error as "error: ...": 0 success, 1 a failure while running,
// 2 bad usage or configuration (naming the option or JSON path), reported before anything is
// written.
void AddBatchCommands(CLI::App& app, std::function<int()>& action, BatchContext context);

// --drain-s and --lock-wait-s, which every command that plays games on workers takes, into
// `drain_s` and `lock_wait_s` (seconds).
void AddStopOptions(CLI::App* command, double& drain_s, double& lock_wait_s);
// --retry-failed, likewise, into `retry_failed` (RunOptions::retry_failed).
void AddRetryOption(CLI::App* command, bool& retry_failed);

// Seconds as the milliseconds RunOptions keeps.
std::chrono::milliseconds Milliseconds(double seconds);

}  // namespace dca
