// How the search settles its questions about noisy fitness. Paper-faithful (fixed samples): the
// rules of DESIGN.md on the tests' means, with the games each test played. Sequential: plays
// further stages of both tests until Wald's SPRT on their paired per-game differences settles
// the question, never beyond either test's game count (docs/statistics.md).
#pragma once

#include <optional>
#include <string>

#include "common/config.h"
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

 private:
  // Plays stages of a and b until the SPRT settles whether the mean of x_a(g) - x_b(g) is
  // above `threshold`, or the pairs reach the smaller of their caps (then the sign of the mean
  // decides). Notes the reason on each test it played on: `above` or `below`, for test a.
  bool SettledAbove(int a, int b, double threshold, const std::string& above,
                    const std::string& below, double* mean_difference = nullptr);

  SequentialConfig sequential_;
  double threshold_se_;
  TestLedger& ledger_;
};

}  // namespace dca
