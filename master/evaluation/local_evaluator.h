// Evaluation in this process: shards a test into match jobs (opponent, game index, seed,
// side), plays them one after another with a runner and pools the outcomes.
#pragma once

#include <vector>

#include "common/config.h"
#include "common/match.h"
#include "master/evaluation/evaluator.h"

namespace dca {

// The optimised team's side in game g: alternating when the config asks, else the side the
// rcss runner is configured for (left by default).
Side SideOfGame(const Config& config, int game_index);

// The jobs of one test, in the order they are played: opponents in config order, games
// 0..n-1 each. Sides alternate by game index when the config asks.
std::vector<MatchJob> ShardTest(const Config& config, const EvaluationRequest& request);

// Pools the outcomes of a test's jobs per opponent with the config's weights.
Fitness Aggregate(const Config& config, const std::vector<MatchJob>& jobs,
                  const std::vector<GameOutcome>& outcomes);

class LocalEvaluator : public Evaluator {
 public:
  LocalEvaluator(const Config& config, MatchRunner& runner) : config_(config), runner_(runner) {}
  Fitness Evaluate(const EvaluationRequest& request) override;

 private:
  const Config& config_;
  MatchRunner& runner_;
};

}  // namespace dca
