// The one thing the search knows about games: ask for a design point's games and get their
// fitness and per-game scores. How and where the games are played (a table, in process, on
// workers) stays behind this.
#pragma once

#include <vector>

#include "common/design_point.h"
#include "common/statistics.h"

namespace dca {

struct EvaluationRequest {
  int test = 0;  // the test index the games belong to (their noise and storage key)
  DesignPoint design;
  int games = 0;       // games against each opponent of the pool...
  int phase = 1;       // for progress reports only: the search's phase
  int first_game = 0;  // ...with game indices first_game .. first_game + games - 1
};

// What a request's games gave.
struct Evaluation {
  Fitness fitness;  // of these games, pooled over the opponents
  // By opponent; empty from an evaluator that knows only each test's summary (a table).
  std::vector<OpponentResult> opponents;
  // The weighted goal difference of each game index, first_game first (GameIndexScores);
  // empty like `opponents`.
  std::vector<double> scores;
  // The goal difference of each game, by opponent then game index (NaN for a missing game), so
  // the scores can be weighed again; empty like `opponents`.
  std::vector<std::vector<double>> by_opponent;
};

class Evaluator {
 public:
  virtual ~Evaluator() = default;
  // Blocks until the games are played. Throws on failure (for example a design point the
  // table lacks).
  virtual Evaluation Evaluate(const EvaluationRequest& request) = 0;

  // The games the search will probably ask for next, likeliest first (for example the next
  // stage of the tests a decision compares). An evaluator with idle capacity may start them
  // early; the results of each Evaluate stay exactly what they would be without. Replaces the
  // previous list; an empty one withdraws it.
  virtual void Anticipate(std::vector<EvaluationRequest> likely) { (void)likely; }
};

}  // namespace dca
