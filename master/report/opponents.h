// The per-opponent breakdown of the report: for each test, the results against each opponent
// of the pool, computed from the games the run database holds (RunStore::LoadJobs).
#pragma once

#include <cstdint>
#include <vector>

#include "common/statistics.h"
#include "master/search/records.h"
#include "master/store/run_store.h"

namespace dca::report {

// One test's stored games, split by opponent.
struct TestBreakdown {
  int test = 0;
  std::vector<OpponentResult> opponents;  // by opponent index; at least `opponent_count`
  int64_t done = 0;                       // games with an outcome
  int64_t failed = 0;                     // jobs that failed for good
  int64_t pending = 0;                    // jobs still queued (a stopped or running run)
};

// The breakdown of every test in `tests`, loaded one test at a time so that a long run's
// millions of games never sit in memory together. A test without stored jobs (a run played
// --in-process, or a table replay) has done == failed == pending == 0. A staged test counts
// only the games below its last stage, not speculative ones beyond it.
std::vector<TestBreakdown> BreakdownByOpponent(const RunStore& store,
                                               const std::vector<TestRecord>& tests,
                                               size_t opponent_count);

}  // namespace dca::report
