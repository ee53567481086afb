// How a sequential search with a game budget spends it (docs/statistics.md "The game budget"):
// a reserve for the confirmation, a share for phase 1, the rest for phase 2, and for each phase
// the precision of its decisions, planned so that the phase's games go where decisions are
// close.
#pragma once

#include <cstdint>

#include "common/config.h"

namespace dca {

// The precision of a decision, in paired game indices ("pairs"): how many it plays before it
// calls two equal tests equal (the sequential test's scale), and the most it plays at all
// (then the sign of the paired mean decides).
struct Precision {
  int tie_pairs = 0;
  int cap_pairs = 0;
  double stage_growth = 0.0;  // a look's stage is at least this share of the pairs so far
  double beats_factor = 1.0;
  bool beats_stay = false;
};

class BudgetPlan {
 public:
  BudgetPlan(const BudgetConfig& config, int opponents, int elements);

  int64_t total() const { return config_.games; }
  int opponents() const { return opponents_; }
  const BudgetConfig& config() const { return config_; }
  // Games kept for the confirmation until phases 1 and 2 are done.
  int64_t reserve() const;
  // The games phases 1 and 2 may play together.
  int64_t search_games() const { return total() - reserve(); }
  // Phase 1's share of search_games().
  int64_t phase1_games() const;

  // Phase 1's precision for the scan of the next element, with `used` games of phase 1 played
  // and `elements_left` scans to go (this one included): what is left, spread over them.
  // `effort`, if known, is what the scans so far played per test, in tie_pairs.
  Precision Phase1(int64_t used, int elements_left, double effort = 0.0) const;
  // Phase 2's precision for a phase of `games` games.
  Precision Phase2(int64_t games) const;
  // The confirmation's precision with `games` games left.
  Precision Confirmation(int64_t games) const;

  // Pairs a test may play at most: what the whole budget would buy it.
  int TestCap() const;

 private:
  Precision FromPairs(double pairs_per_test, double effort, double cap_factor) const;

  BudgetConfig config_;
  int opponents_;
  int elements_;
};

}  // namespace dca
