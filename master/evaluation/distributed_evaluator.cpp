#include "master/evaluation/distributed_evaluator.h"

#include <chrono>
#include <utility>

#include <spdlog/spdlog.h>

#include "master/evaluation/sharding.h"

namespace dca {

std::vector<MatchJob> DistributedEvaluator::SpeculativeJobs(
    const EvaluationRequest& request) const {
  std::vector<MatchJob> jobs;
  for (const EvaluationRequest& likely : likely_) {
    for (MatchJob& job : ShardTest(config_, likely)) {
      const bool asked = job.test == request.test && job.game_index >= request.first_game &&
                         job.game_index < request.first_game + request.games;
      if (!asked) {
        jobs.push_back(std::move(job));
      }
    }
  }
  return jobs;
}

Evaluation DistributedEvaluator::Evaluate(const EvaluationRequest& request) {
  using Clock = std::chrono::steady_clock;
  std::vector<JobRecord> stored =
      store_.EnsureJobs(ShardTest(config_, request), RunStore::OnConflict::kParkGuesses);
  int64_t already_done = 0;
  for (const JobRecord& job : stored) {
    already_done += job.state == "done";
  }
  if (already_done > 0) {
    spdlog::info("test {}: {} of {} games already in the database", request.test, already_done,
                 stored.size());
  }

  const Clock::time_point start = Clock::now();
  auto record_progress = [&](const BrokerStats& stats, int64_t done, int64_t total) {
    // What `dca-master status` shows while the test runs.
    store_.PutInfo("progress", {{"test", request.test},
                                {"phase", request.phase},
                                {"design", request.design.ToString()},
                                {"games_done", done},
                                {"games_asked", total}});
    store_.PutInfo("broker", StatusJson(stats));
  };
  record_progress(broker_.stats(), already_done, static_cast<int64_t>(stored.size()));
  auto progress = [&](const BrokerStats& stats, int64_t done, int64_t total) {
    record_progress(stats, done, total);
    const double seconds = std::chrono::duration<double>(Clock::now() - start).count();
    const double rate = static_cast<double>(done - already_done) / std::max(seconds, 1e-9);
    const double eta = rate > 0 ? static_cast<double>(total - done) / rate : 0.0;
    spdlog::info(
        "test {}: {}/{} games | {} workers, {}/{} slots busy | {} games/s, ETA {:.0f} "
        "s | best {}",
        request.test, done, total, stats.workers, stats.busy, stats.slots,
        // Real games come a few a second at most: whole numbers would say 0.
        fmt::format(fmt::runtime(rate >= 100 ? "{:.0f}" : "{:.2f}"), rate), eta, best_so_far_());
  };
  // A phase-2 test holds tens of thousands of jobs: hand them over and pool them in place
  // rather than copy them (and their design points) again.
  const std::vector<JobRecord> finished =
      broker_.Play(std::move(stored), SpeculativeJobs(request), stop_, progress);
  GamePool pool(config_, request);
  for (const JobRecord& job : finished) {
    if (job.outcome) {
      pool.Add(job.match, *job.outcome);
    }
  }
  return pool.Finish();
}

}  // namespace dca
