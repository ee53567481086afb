// Evaluation in this process: plays a test's games (master/evaluation/sharding.h) one after
// another with a runner and pools the outcomes. A game that throws is played again up to
// transport.max_attempts; then it is left out (transport.allow_failed_games) or ends the run.
#pragma once

#include <optional>

#include "common/config.h"
#include "common/match.h"
#include "master/evaluation/evaluator.h"

namespace dca {

class LocalEvaluator : public Evaluator {
 public:
  LocalEvaluator(const Config& config, MatchRunner& runner) : config_(config), runner_(runner) {}
  Evaluation Evaluate(const EvaluationRequest& request) override;

 private:
  std::optional<GameOutcome> PlayWithRetries(const MatchJob& job);

  const Config& config_;
  MatchRunner& runner_;
};

}  // namespace dca
