// The query subcommands of dca-master that follow a run while it goes on: matches (one line
// per game), status (where the run stands), workers (every worker's totals) and export (every
// table as CSV). They open the
// database read-only and never change it. docs/queries.md documents them.
#pragma once

#include <chrono>
#include <functional>
#include <iostream>
#include <ostream>

#include <CLI/CLI.hpp>

namespace dca {

// Where the commands print and what time it is; the tests replace all three.
struct QueryContext {
  std::ostream* out = &std::cout;
  std::ostream* err = &std::cerr;
  std::function<std::chrono::system_clock::time_point()> now;  // empty: the system clock
};

// Registers the subcommands on `app`. Parsing one sets `action` to run it; the action returns
// the exit code, having printed any error itself as "error: ...": 0 success, 1 a failure
// while reading (say, no such database), 2 a bad argument (naming the option).
void AddQueryCommands(CLI::App& app, std::function<int()>& action, QueryContext context = {});

}  // namespace dca
