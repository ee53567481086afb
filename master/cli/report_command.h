// The `report` subcommand of dca-master: writes one self-contained HTML page about a run
// (master/report/report.h) from its database, read-only, also while the run goes on.
#pragma once

#include <functional>

#include <CLI/CLI.hpp>

namespace dca {

// Adds `report --db D --out FILE.html` to `app`. When the subcommand is chosen, its callback
// sets `action` to what MasterMain runs after parsing, which returns the exit code: 0 written,
// 2 bad usage (nothing read or written), 1 the database could not be read or the page not
// written. Errors are printed to stderr as "error: ..."; other exceptions propagate.
void AddReportCommand(CLI::App& app, std::function<int()>& action);

}  // namespace dca
