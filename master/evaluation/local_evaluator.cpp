#include "master/evaluation/local_evaluator.h"

#include <chrono>

#include <spdlog/spdlog.h>

namespace dca {

Side SideOfGame(const Config& config, int game_index) {
  if (config.alternate_sides) {
    return game_index % 2 == 1 ? Side::kRight : Side::kLeft;
  }
  return config.evaluation_kind == "rcss" && config.rcss.side == "right" ? Side::kRight
                                                                         : Side::kLeft;
}

std::vector<MatchJob> ShardTest(const Config& config, const EvaluationRequest& request) {
  std::vector<MatchJob> jobs;
  jobs.reserve(config.opponents.size() * static_cast<size_t>(request.games));
  for (int o = 0; o < static_cast<int>(config.opponents.size()); ++o) {
    for (int g = 0; g < request.games; ++g) {
      MatchJob job;
      job.test = request.test;
      job.opponent = o;
      job.game_index = g;
      job.seed = GameSeed(config.seed, o, g);
      job.side = SideOfGame(config, g);
      job.design = request.design;
      jobs.push_back(std::move(job));
    }
  }
  return jobs;
}

Fitness Aggregate(const Config& config, const std::vector<MatchJob>& jobs,
                  const std::vector<GameOutcome>& outcomes) {
  std::vector<OpponentResult> results(config.opponents.size());
  for (size_t i = 0; i < jobs.size(); ++i) {
    results.at(jobs[i].opponent).AddGame(outcomes[i].goals_for, outcomes[i].goals_against);
  }
  return PoolFitness(results, config.OpponentWeights());
}

Fitness LocalEvaluator::Evaluate(const EvaluationRequest& request) {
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
  return Aggregate(config_, jobs, outcomes);
}

}  // namespace dca
