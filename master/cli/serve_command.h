// The `serve` subcommand of dca-master: a read-only dashboard of one run or of every run in a
// folder, with a JSON API and Prometheus metrics (master/serve/, docs/serve.md).
#pragma once

#include <atomic>
#include <functional>
#include <iostream>
#include <ostream>

#include <CLI/CLI.hpp>

namespace dca {

struct ServeContext {
  const std::atomic<bool>* stop = nullptr;      // set by SIGINT/SIGTERM once handlers are in
  std::function<void()> install_stop_handlers;  // called before serving
  std::ostream* out = &std::cout;
  std::ostream* err = &std::cerr;
};

// Adds `serve (--db D ... | --runs DIR) [--listen HOST:PORT] [--allow-remote]`. The action
// serves until SIGINT or SIGTERM and returns the exit code: 0 after such a stop, 2 bad usage
// (nothing served), 1 the address could not be bound.
void AddServeCommand(CLI::App& app, std::function<int()>& action, ServeContext context);

}  // namespace dca
