#include "master/report/opponents.h"

#include <algorithm>
#include <limits>
#include <map>

namespace dca::report {

namespace {

// How many game indices a staged test used: the fewest whose done games add up to its game
// count. Its jobs beyond are speculative games it did not ask for (or has not yet).
int OwnGamesPerOpponent(const std::vector<JobRecord>& jobs, int64_t games) {
  std::map<int, int64_t> done_by_index;
  for (const JobRecord& job : jobs) {
    done_by_index[job.match.game_index] += job.state == "done";
  }
  int64_t done = 0;
  for (const auto& [index, count] : done_by_index) {
    if (done >= games) {
      return index;
    }
    done += count;
  }
  return std::numeric_limits<int>::max();
}

}  // namespace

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
    const std::vector<JobRecord> jobs = store.LoadJobs(filter);
    const int games_below = test.stopped.empty() ? std::numeric_limits<int>::max()
                                                 : OwnGamesPerOpponent(jobs, test.fitness.games);
    for (const JobRecord& job : jobs) {
      if (job.match.game_index >= games_below) {
        continue;  // a speculative game beyond the test's last stage
      }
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
