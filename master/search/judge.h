// How the search settles its questions about noisy fitness. Paper-faithful (fixed samples): the
// rules of DESIGN.md on the tests' means, with the games each test played. Sequential: plays
// further stages of both tests until Wald's SPRT on their paired per-game differences settles
// the question, never beyond either test's game count (docs/statistics.md).
#pragma once

#include <optional>
#include <string>

#include "common/config.h"
#include "master/search/budget.h"
#include "master/search/ledger.h"

namespace dca {

// P = 1 if delta <= 0, else exp(-delta / T), with delta = f(current) - f(candidate).
double AcceptanceProbability(double current_value, double candidate_value, double temperature);

class Judge {
 public:
  // `threshold_se` is phase 1's k: a constraint needs a difference of k standard errors.
  Judge(SequentialConfig sequential, double threshold_se, TestLedger& ledger)
      : sequential_(sequential), threshold_se_(threshold_se), ledger_(ledger) {}

  // Whether decisions play stages (sequential stopping) or read the tests' fixed samples.
  bool sequential() const { return sequential_.enabled; }

  // With a game budget: the precision of the decisions from now on (BudgetPlan). Without, the
  // config's indifference and each test's game count.
  void SetPrecision(std::optional<Precision> precision) { precision_ = precision; }

  enum class Step { kDrop, kRise, kFlat };
  // The scan's step from test `before` to test `after`, the next rank: does f fall or rise?
  Step Compare(int before, int after);

  // Whether test `candidate` is better than test `incumbent`.
  bool Beats(int candidate, int incumbent);

  struct Difference {
    int better = 0;
    int worse = 0;
    double difference = 0.0;  // f(better) - f(worse), paired where sequential
    double threshold = 0.0;   // what it had to exceed
  };
  // Whether tests a and b differ enough to induce a constraint, and which is better.
  std::optional<Difference> Differ(int a, int b);

  // The Metropolis decision on `candidate` against `current` at temperature t with the draw u:
  // accept when u < P. Sets *probability to P (from the paired difference where sequential).
  bool Accepts(int candidate, int current, double t, double u, double* probability);

  // Sequential only: whether test `answer` is better than test `initial` at the one-sided
  // error rate `alpha` (an SPRT of "no better" against "better by twice the indifference",
  // which stops early only to confirm). Unconfirmed when the games ran out: then the sign of
  // the paired mean decides, the start on a tie.
  struct Confirmation {
    bool better = false;
    bool confirmed = false;  // by the SPRT
    double mean = 0.0;       // of the paired differences answer - initial
    int pairs = 0;
  };
  Confirmation Confirms(int answer, int initial, double alpha);

 private:
  // Is the mean of x_a(g) - x_b(g) above threshold + indifferences * the indifference?
  struct Question {
    const char* kind;  // for DecisionRecord
    int a = 0;
    int b = 0;
    double threshold = 0.0;
    int indifferences = 0;
    std::string above;  // test a's `stopped` for each answer
    std::string below;
    bool stops_below = true;  // false: only "above" ends the test early
  };
  struct Answer {
    bool above = false;
    bool settled = false;  // by the SPRT, not the cap
    double mean = 0.0;     // of the paired differences
    double threshold = 0.0;
  };
  // Plays stages of a and b until the SPRT settles the question, or the pairs reach the cap
  // (the smaller of the tests' caps and the precision's; then the sign of the mean decides).
  // Notes the reason on each test it played on. `alpha`, if given, replaces the config's.
  Answer Settle(const Question& question, std::optional<double> alpha = std::nullopt);

  SequentialConfig sequential_;
  std::optional<Precision> precision_;
  double threshold_se_;
  TestLedger& ledger_;
};

}  // namespace dca
