// The sharding of a test into games: the jobs of a request (opponent, game index, common seed,
// side) and the pooling of their outcomes into the test's Evaluation. Every evaluator and the
// batches shard with these, so a game is the same game whoever plays it.
#pragma once

#include <vector>

#include "common/config.h"
#include "common/match.h"
#include "master/evaluation/evaluator.h"

namespace dca {

// The optimised team's side in game g: alternating when the config asks, else the side the
// rcss runner is configured for (left by default).
Side SideOfGame(const Config& config, int game_index);

// The jobs of one request, in the order they are played: opponents in config order, games
// first_game.. each. Sides alternate by game index when the config asks; seeds are common to
// all tests unless the config turns common random numbers off.
std::vector<MatchJob> ShardTest(const Config& config, const EvaluationRequest& request);

// Collects a request's outcomes (in any order, failed games left out) into its Evaluation:
// per-opponent results pooled with the config's weights, each game's goal difference, and the
// score of each game index (WeightedGameScores), so the mean of the scores is the fitness.
class GamePool {
 public:
  GamePool(const Config& config, const EvaluationRequest& request);
  void Add(const MatchJob& job, const GameOutcome& outcome);
  Evaluation Finish() const;

 private:
  std::vector<double> weights_;
  int first_game_;
  std::vector<OpponentResult> opponents_;
  std::vector<std::vector<double>> by_opponent_;  // goal difference by opponent, game index
};

}  // namespace dca
