#include "master/serve/snapshot.h"

#include <algorithm>

#include "master/query/matches.h"
#include "master/query/model.h"
#include "master/query/workers.h"

namespace dca::serve {

RunSnapshot ReadSnapshot(const RunStore& store, std::chrono::system_clock::time_point now,
                         bool with_model) {
  RunSnapshot s;
  s.db = store.path().filename().string();
  store.ReadConsistently([&] {
    s.status = ReadStatus(store, now);
    s.config = store.StoredConfig();
    s.progress = store.Info("progress");
    s.tests = store.LoadTests();
    s.constraints = store.LoadConstraints();
    s.outcomes = store.LoadOutcomeTotals();
    s.workers = ReadWorkers(store);
    s.failures = store.LatestFailures(kLatestFailures);
    if (with_model && s.status.kind == "search") {
      try {
        s.model = ReadRunModel(store, /*forecasts=*/false);
      } catch (const std::runtime_error& e) {
        s.no_model = e.what();
      }
    }
  });
  if (s.config) {
    s.opponents = OpponentNames(*s.config);
  }
  return s;
}

std::vector<report::TestBreakdown> BreakdownFromTotals(const std::vector<TestRecord>& tests,
                                                       const std::vector<OutcomeTotals>& outcomes,
                                                       size_t opponents) {
  std::vector<report::TestBreakdown> breakdowns;
  breakdowns.reserve(tests.size());
  for (const TestRecord& test : tests) {
    report::TestBreakdown b;
    b.test = test.index;
    b.opponents.resize(opponents);
    // Both are ordered by test: the totals of this test are one run of them.
    auto it =
        std::lower_bound(outcomes.begin(), outcomes.end(), int64_t{test.index},
                         [](const OutcomeTotals& t, int64_t index) { return t.test < index; });
    for (; it != outcomes.end() && it->test == test.index; ++it) {
      const size_t opponent = static_cast<size_t>(std::max(it->opponent, 0));
      if (opponent >= b.opponents.size()) {
        b.opponents.resize(opponent + 1);
      }
      b.opponents[opponent] = it->result();
      b.done += it->jobs.done;
      b.failed += it->jobs.failed;
      b.pending += it->jobs.queued();
    }
    breakdowns.push_back(std::move(b));
  }
  return breakdowns;
}

}  // namespace dca::serve
