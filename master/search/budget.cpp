#include "master/search/budget.h"

#include <algorithm>
#include <cmath>

namespace dca {

namespace {

// The shares and factors below are the search benchmark's best (docs/benchmarks.md "The game
// budget"); each was varied alone on the mixed family and kept where the median share peaked.

// The confirmation's reserve: enough pairs to confirm a real improvement at alpha 0.01.
constexpr double kConfirmationShare = 0.05;
// The model's race: a few proposals, each raced against the search's answer on common seeds.
constexpr double kRaceShare = 0.10;
constexpr double kRaceCapFactor = 1.5;
// Phase 1 decides the constraints and nearly all of the answer; phase 2 polishes it.
constexpr double kPhase1Share = 0.8;
// Phase 2 plans for this many candidates; its temperature falls with the games spent.
constexpr int kPhase2Tests = 20;
// What a test plays per tie_pairs before the scans have measured it (they measure it at once).
constexpr double kPhase1Effort = 0.4;
constexpr double kPhase2Effort = 1.0;
// A decision may play this many times tie_pairs: beyond, the sign of the paired mean decides.
// More lets a few close decisions eat the phase.
constexpr double kPhase1CapFactor = 1.5;
constexpr double kPhase2CapFactor = 2.0;
constexpr double kConfirmationCapFactor = 1.5;
// Below this many pairs the plug-in variance is too rough for the sequential test.
constexpr double kFewestPairs = 10.0;

Precision FromPairs(double pairs_per_test, double effort, double cap_factor) {
  const double tie = std::clamp(pairs_per_test / effort, kFewestPairs, 1e9);
  return {static_cast<int>(tie), static_cast<int>(std::min(tie * cap_factor, 1e9))};
}

}  // namespace

BudgetPlan::BudgetPlan(const BudgetConfig& config, int opponents, int elements, bool model_race)
    : config_(config),
      opponents_(std::max(opponents, 1)),
      elements_(std::max(elements, 1)),
      model_race_(model_race) {}

int64_t BudgetPlan::reserve() const {
  return static_cast<int64_t>(std::llround(kConfirmationShare * static_cast<double>(total())));
}

int64_t BudgetPlan::race_reserve() const {
  return model_race_ ? static_cast<int64_t>(std::llround(kRaceShare * static_cast<double>(total())))
                     : 0;
}

int64_t BudgetPlan::phase1_games() const {
  return static_cast<int64_t>(std::llround(kPhase1Share * static_cast<double>(search_games())));
}

Precision BudgetPlan::Phase1(int64_t used, int elements_left, double effort) const {
  // A scan plays about (n + 1) / 2 new tests: the ranks up to the peak and one past it.
  const double tests_left = std::max(elements_left, 1) * (elements_ + 1) / 2.0;
  const double games_left = static_cast<double>(std::max<int64_t>(phase1_games() - used, 0));
  return FromPairs(games_left / (opponents_ * tests_left), effort > 0.0 ? effort : kPhase1Effort,
                   kPhase1CapFactor);
}

Precision BudgetPlan::Phase2(int64_t games) const {
  return FromPairs(static_cast<double>(games) / (opponents_ * kPhase2Tests), kPhase2Effort,
                   kPhase2CapFactor);
}

int64_t BudgetPlan::RaceLimit(int64_t grown_from) const {
  if (grown_from <= 0) {
    return total() - reserve();
  }
  return total() - static_cast<int64_t>(std::llround(kConfirmationShare *
                                                     static_cast<double>(total() - grown_from)));
}

Precision BudgetPlan::Race(int64_t games, int candidates) const {
  // Each proposal's decision may play both its own new test and the answer beyond its games.
  const double pairs = static_cast<double>(games) / (2.0 * opponents_ * std::max(candidates, 1));
  return FromPairs(pairs, kRaceCapFactor, kRaceCapFactor);
}

Precision BudgetPlan::Confirmation(int64_t games) const {
  // Both tests may need games: the answer's new test, and test 0 beyond what it has.
  const double pairs = static_cast<double>(games) / (2.0 * opponents_);
  Precision precision;
  precision.cap_pairs = static_cast<int>(std::clamp(pairs, 1.0, 1e9));
  precision.tie_pairs =
      static_cast<int>(std::max(kFewestPairs, precision.cap_pairs / kConfirmationCapFactor));
  return precision;
}

int BudgetPlan::TestCap() const {
  return static_cast<int>(std::clamp(static_cast<double>(total()) / opponents_, 2.0, 1e9));
}

}  // namespace dca
