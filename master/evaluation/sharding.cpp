#include "master/evaluation/sharding.h"

#include <limits>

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
    for (int g = request.first_game; g < request.first_game + request.games; ++g) {
      MatchJob job;
      job.test = request.test;
      job.opponent = o;
      job.game_index = g;
      job.seed = config.common_random_numbers ? GameSeed(config.seed, o, g)
                                              : TestGameSeed(config.seed, request.test, o, g);
      job.side = SideOfGame(config, g);
      job.design = request.design;
      jobs.push_back(std::move(job));
    }
  }
  return jobs;
}

GamePool::GamePool(const Config& config, const EvaluationRequest& request)
    : weights_(config.OpponentWeights()),
      first_game_(request.first_game),
      opponents_(config.opponents.size()),
      by_opponent_(config.opponents.size(),
                   std::vector<double>(static_cast<size_t>(request.games),
                                       std::numeric_limits<double>::quiet_NaN())) {}

void GamePool::Add(const MatchJob& job, const GameOutcome& outcome) {
  opponents_.at(job.opponent).AddGame(outcome.goals_for, outcome.goals_against);
  by_opponent_.at(job.opponent).at(static_cast<size_t>(job.game_index - first_game_)) =
      outcome.goals_for - outcome.goals_against;
}

Evaluation GamePool::Finish() const {
  Evaluation evaluation;
  evaluation.fitness = PoolFitness(opponents_, weights_);
  evaluation.opponents = opponents_;
  evaluation.scores = WeightedGameScores(by_opponent_, weights_);
  evaluation.by_opponent = by_opponent_;
  return evaluation;
}

}  // namespace dca
