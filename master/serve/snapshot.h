// Everything the pages and the API of `dca-master serve` show of one run, read from one
// snapshot of its database. What is read does not grow with the games: the tests, the
// constraints and the store's summaries (job and worker totals, recent activity, the index of
// failed attempts), never the jobs themselves.
#pragma once

#include <chrono>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "master/query/model.h"
#include "master/query/status.h"
#include "master/query/workers.h"
#include "master/report/opponents.h"
#include "master/store/run_store.h"

namespace dca::serve {

// How many of the latest failed attempts a run page lists.
inline constexpr int kLatestFailures = 20;

struct RunSnapshot {
  std::string db;  // the file
  RunStatus status;
  std::optional<nlohmann::json> config;
  std::optional<nlohmann::json> progress;  // info.progress
  std::vector<TestRecord> tests;
  std::vector<InducedConstraint> constraints;
  std::vector<OutcomeTotals> outcomes;
  std::vector<WorkerLine> workers;
  std::vector<FailedAttempt> failures;  // the latest, newest first
  std::vector<std::string> opponents;   // names by index
  std::optional<RunModel> model;        // a search's, when its games identify one
  std::string no_model;                 // else why not
};

// `with_model`: fit the fitness model of a search's stored games too (it reads every game: only
// the pages that show it ask for it).
RunSnapshot ReadSnapshot(const RunStore& store, std::chrono::system_clock::time_point now,
                         bool with_model);

// The results per opponent of each of `tests`, from the job totals: every stored game of a test
// counts, including the speculative games a staged test played beyond its last stage.
std::vector<report::TestBreakdown> BreakdownFromTotals(const std::vector<TestRecord>& tests,
                                                       const std::vector<OutcomeTotals>& outcomes,
                                                       size_t opponents);

}  // namespace dca::serve
