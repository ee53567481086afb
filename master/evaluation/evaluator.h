// The one thing the search knows about games: ask for a design point's fitness over n games.
// How and where the games are played (a table, in process, on workers) stays behind this.
#pragma once

#include "common/design_point.h"
#include "common/statistics.h"

namespace dca {

struct EvaluationRequest {
  int test = 0;  // the test index the games belong to (their noise and storage key)
  DesignPoint design;
  int games = 0;  // games against each opponent of the pool
  int phase = 1;  // for progress reports only: the search's phase
};

class Evaluator {
 public:
  virtual ~Evaluator() = default;
  // Blocks until the games are played. Throws on failure (for example a design point the
  // table lacks).
  virtual Fitness Evaluate(const EvaluationRequest& request) = 0;
};

}  // namespace dca
