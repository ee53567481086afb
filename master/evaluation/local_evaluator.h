// Evaluation in this process: plays a test's games (master/evaluation/sharding.h) one after
// another with a runner and pools the outcomes.
#pragma once

#include "common/config.h"
#include "common/match.h"
#include "master/evaluation/evaluator.h"

namespace dca {

class LocalEvaluator : public Evaluator {
 public:
  LocalEvaluator(const Config& config, MatchRunner& runner) : config_(config), runner_(runner) {}
  Evaluation Evaluate(const EvaluationRequest& request) override;

 private:
  const Config& config_;
  MatchRunner& runner_;
};

}  // namespace dca
