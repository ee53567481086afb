// `dca-master report`: one self-contained HTML page about a run, for people. It shows the
// run's name, state and config (opponents, weights, budgets), the per-test table in the
// shape of the paper's tables, a plot of goal difference per test, the results per opponent
// and the induced constraints as a drawn partial order. The page uses inline CSS and inline
// SVG only: no script, no external file, no network, so it can be mailed or archived as is.
// docs/report.md describes the page.
#pragma once

#include <chrono>
#include <filesystem>
#include <string>
#include <string_view>

#include "master/store/run_store.h"

namespace dca {

struct ReportOptions {
  // The Graphviz program that draws the constraint graph, looked up on PATH unless it holds a
  // '/'. When it is missing or fails, the page shows the DOT text and says why.
  std::string dot_program = "dot";
  // A hung layout must not hang the report.
  std::chrono::milliseconds dot_timeout = std::chrono::seconds(30);
  // What the page gives as its time of writing; empty: now, in UTC.
  std::string generated_at;
};

// The page for the run in `store` (which may still be running). Reads only; throws
// StoreError if the store cannot be read.
std::string RenderReport(const RunStore& store, const ReportOptions& options);

// Writes `contents` to `path` through a new file in the same directory that is renamed over
// `path` once complete, so a reader (or a browser reloading the page) never sees half a file
// and a failure leaves any earlier file as it was. Throws std::runtime_error naming the file.
void WriteFileAtomically(const std::filesystem::path& path, std::string_view contents);

}  // namespace dca
