#include "master/evaluation/local_evaluator.h"

#include <chrono>

#include <spdlog/spdlog.h>

#include "master/evaluation/sharding.h"

namespace dca {

Evaluation LocalEvaluator::Evaluate(const EvaluationRequest& request) {
  using Clock = std::chrono::steady_clock;
  const std::vector<MatchJob> jobs = ShardTest(config_, request);
  std::vector<GameOutcome> outcomes;
  outcomes.reserve(jobs.size());
  const Clock::time_point start = Clock::now();
  Clock::time_point last_report = start;
  for (const MatchJob& job : jobs) {
    outcomes.push_back(runner_.Play(job));
    const Clock::time_point now = Clock::now();
    if (now - last_report > std::chrono::seconds(2)) {
      last_report = now;
      const double seconds = std::chrono::duration<double>(now - start).count();
      const double rate = static_cast<double>(outcomes.size()) / seconds;
      spdlog::info("test {}: {}/{} games, {:.0f} games/s, ETA {:.0f} s", request.test,
                   outcomes.size(), jobs.size(), rate,
                   static_cast<double>(jobs.size() - outcomes.size()) / rate);
    }
  }
  GamePool pool(config_, request);
  for (size_t i = 0; i < jobs.size(); ++i) {
    pool.Add(jobs[i], outcomes[i]);
  }
  return pool.Finish();
}

}  // namespace dca
