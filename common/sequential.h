// Sequential decisions on noisy fitness (docs/statistics.md): Wald's sequential probability
// ratio test on the mean of paired per-game differences, with the variance plugged in from the
// sample, as Fishtest does. A test looks at its sample after each stage of games and stops as
// soon as the question "is the mean above this threshold?" is settled.
#pragma once

#include <vector>

#include "common/statistics.h"

namespace dca {

struct SequentialTestConfig {
  double alpha = 0.05;         // P(answer "above" | mean = threshold - indifference)
  double beta = 0.05;          // P(answer "below" | mean = threshold + indifference)
  double indifference = 0.15;  // delta > 0, in goals per game: closer than this, either answer
};

enum class Verdict { kUndecided, kAbove, kBelow };

// log L(mean = t + delta) / L(mean = t - delta) of a normal sample with the sample's variance:
// (2 delta / s^2) * n * (mean - t). A sample without spread gives +-infinity (or 0 at mean t).
double SprtLogLikelihoodRatio(const RunningStats& sample, double threshold, double indifference);

// kAbove once the ratio reaches log((1 - beta) / alpha), kBelow once it falls to
// log(beta / (1 - alpha)), else kUndecided; kUndecided with fewer than `min_count` values
// (the plug-in variance of a handful of games is too rough to stop on).
Verdict SprtVerdict(const SequentialTestConfig& config, const RunningStats& sample,
                    double threshold, int min_count = 10);

// The per-game differences a[g] - b[g] over the game indices both samples have: with common
// random numbers game g of two candidates met the same player types, so the difference
// cancels what they share. a and b hold one score per game index (Evaluation::scores); an
// index where either is NaN (a failed game) is left out.
RunningStats PairedDifferences(const std::vector<double>& a, const std::vector<double>& b);

}  // namespace dca
