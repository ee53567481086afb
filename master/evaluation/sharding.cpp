#include "master/evaluation/sharding.h"

#include <algorithm>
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
      weighted_sum_(static_cast<size_t>(request.games), 0.0),
      weights_seen_(static_cast<size_t>(request.games), 0) {
  for (double w : weights_) {
    positive_weights_ += w > 0.0;
  }
}

void GamePool::Add(const MatchJob& job, const GameOutcome& outcome) {
  opponents_.at(job.opponent).AddGame(outcome.goals_for, outcome.goals_against);
  const double w = weights_.at(job.opponent);
  if (w > 0.0) {
    const size_t g = static_cast<size_t>(job.game_index - first_game_);
    weighted_sum_.at(g) += w * (outcome.goals_for - outcome.goals_against);
    ++weights_seen_.at(g);
  }
}

Evaluation GamePool::Finish() const {
  double total_weight = 0.0;
  for (double w : weights_) {
    total_weight += std::max(w, 0.0);
  }
  Evaluation evaluation;
  evaluation.fitness = PoolFitness(opponents_, weights_);
  evaluation.opponents = opponents_;
  evaluation.scores.reserve(weighted_sum_.size());
  for (size_t g = 0; g < weighted_sum_.size(); ++g) {
    evaluation.scores.push_back(weights_seen_[g] == positive_weights_
                                    ? weighted_sum_[g] / total_weight
                                    : std::numeric_limits<double>::quiet_NaN());
  }
  return evaluation;
}

}  // namespace dca
