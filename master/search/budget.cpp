#include "master/search/budget.h"

#include <algorithm>
#include <cmath>

namespace dca {

BudgetPlan::BudgetPlan(const BudgetConfig& config, int opponents, int elements)
    : config_(config), opponents_(std::max(opponents, 1)), elements_(std::max(elements, 1)) {}

int64_t BudgetPlan::reserve() const {
  return static_cast<int64_t>(std::llround(config_.confirm_share * static_cast<double>(total())));
}

int64_t BudgetPlan::phase1_games() const {
  return static_cast<int64_t>(
      std::llround(config_.phase1_share * static_cast<double>(search_games())));
}

Precision BudgetPlan::FromPairs(double pairs_per_test, double effort, double cap_factor) const {
  const double tie = std::max(10.0, pairs_per_test / (effort > 0.0 ? effort : config_.effort));
  Precision precision;
  precision.tie_pairs = static_cast<int>(std::min(tie, 1e9));
  precision.cap_pairs =
      static_cast<int>(std::min(std::max(tie * cap_factor, 10.0), 1e9));
  precision.stage_growth = config_.stage_growth;
  precision.beats_factor = config_.beats_factor;
  precision.beats_stay = config_.beats_stay;
  return precision;
}

Precision BudgetPlan::Phase1(int64_t used, int elements_left, double effort) const {
  // A scan plays about (n + 1) / 2 new tests: the ranks up to the peak and one past it.
  const double tests_left = std::max(elements_left, 1) * (elements_ + 1) / 2.0;
  const double games_left = static_cast<double>(std::max<int64_t>(phase1_games() - used, 0));
  return FromPairs(games_left / (opponents_ * tests_left), effort, config_.cap_factor);
}

Precision BudgetPlan::Phase2(int64_t games) const {
  return FromPairs(static_cast<double>(games) / (opponents_ * config_.phase2_tests),
                   config_.effort2, config_.cap_factor2);
}

Precision BudgetPlan::Confirmation(int64_t games) const {
  // Both tests may need games: the answer's new test, and test 0 beyond what it has.
  const double pairs = static_cast<double>(games) / (2.0 * opponents_);
  Precision precision;
  precision.cap_pairs = static_cast<int>(std::clamp(pairs, 1.0, 1e9));
  precision.tie_pairs =
      static_cast<int>(std::max(10.0, precision.cap_pairs / config_.cap_factor));
  precision.stage_growth = config_.stage_growth;
  return precision;
}

int BudgetPlan::TestCap() const {
  return static_cast<int>(
      std::clamp(static_cast<double>(total()) / opponents_, 2.0, 1e9));
}

}  // namespace dca
