// `dca-master run`: runs the DCA search of a config into a run database, or resumes it there.
#pragma once

#include <string>
#include <vector>

#include "common/config.h"
#include "master/search/records.h"
#include "master/store/run_store.h"

namespace dca {

struct RunSummary {
  TestRecord best;
  int tests = 0;           // tests in the run, replayed ones included
  int replayed_tests = 0;  // tests answered from the database instead of played
  bool already_finished = false;
};

// The JSON paths at which two configs differ, e.g. "search.phase2.t_step", "opponents[1].weight".
std::vector<std::string> DifferingPaths(const nlohmann::json& a, const nlohmann::json& b,
                                        const std::string& path = "");

// Runs the search with the config's evaluation kind, writing every test and constraint to the
// store as it goes. A store that holds tests of this config resumes: stored tests are replayed
// (not played again) and the search continues after them. Throws on failure.
RunSummary RunSearch(const Config& config, RunStore& store);

}  // namespace dca
