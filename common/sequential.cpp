#include "common/sequential.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

namespace dca {

double SprtLogLikelihoodRatio(const RunningStats& sample, double threshold, double indifference) {
  if (!(indifference > 0.0)) {
    throw std::invalid_argument("SPRT: the indifference must be positive");
  }
  const double excess = static_cast<double>(sample.count()) * (sample.mean() - threshold);
  const double variance = sample.variance();
  if (variance > 0.0) {
    return 2.0 * indifference * excess / variance;
  }
  if (excess == 0.0) {
    return 0.0;
  }
  return excess > 0.0 ? std::numeric_limits<double>::infinity()
                      : -std::numeric_limits<double>::infinity();
}

Verdict SprtVerdict(const SequentialTestConfig& config, const RunningStats& sample,
                    double threshold, int min_count) {
  if (!(config.alpha > 0.0 && config.alpha < 0.5 && config.beta > 0.0 && config.beta < 0.5)) {
    throw std::invalid_argument("SPRT: alpha and beta must be in (0, 0.5)");
  }
  if (sample.count() < std::max(2, min_count)) {
    return Verdict::kUndecided;
  }
  const double llr = SprtLogLikelihoodRatio(sample, threshold, config.indifference);
  if (llr >= std::log((1.0 - config.beta) / config.alpha)) {
    return Verdict::kAbove;
  }
  if (llr <= std::log(config.beta / (1.0 - config.alpha))) {
    return Verdict::kBelow;
  }
  return Verdict::kUndecided;
}

RunningStats PairedDifferences(const std::vector<double>& a, const std::vector<double>& b) {
  RunningStats differences;
  const size_t shared = std::min(a.size(), b.size());
  for (size_t g = 0; g < shared; ++g) {
    if (!std::isnan(a[g]) && !std::isnan(b[g])) {  // a game failed (allow_failed_games)
      differences.Add(a[g] - b[g]);
    }
  }
  return differences;
}

}  // namespace dca
