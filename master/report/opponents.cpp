#include "master/report/opponents.h"

#include <algorithm>

namespace dca::report {

std::vector<TestBreakdown> BreakdownByOpponent(const RunStore& store,
                                               const std::vector<TestRecord>& tests,
                                               size_t opponent_count) {
  std::vector<TestBreakdown> breakdowns;
  breakdowns.reserve(tests.size());
  for (const TestRecord& test : tests) {
    TestBreakdown breakdown;
    breakdown.test = test.index;
    breakdown.opponents.resize(opponent_count);
    JobFilter filter;
    filter.test = test.index;
    for (const JobRecord& job : store.LoadJobs(filter)) {
      if (job.state == "failed") {
        ++breakdown.failed;
        continue;
      }
      if (job.state != "done" || !job.outcome) {
        ++breakdown.pending;
        continue;
      }
      // The store only holds indices into the config's pool, but a game of an opponent the
      // pool does not name stays visible (as an extra column) rather than being dropped.
      const size_t opponent = static_cast<size_t>(std::max(job.match.opponent, 0));
      if (opponent >= breakdown.opponents.size()) {
        breakdown.opponents.resize(opponent + 1);
      }
      breakdown.opponents[opponent].AddGame(job.outcome->goals_for, job.outcome->goals_against);
      ++breakdown.done;
    }
    breakdowns.push_back(std::move(breakdown));
  }
  return breakdowns;
}

}  // namespace dca::report
