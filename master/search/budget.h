// How a sequential search with a game budget spends it (docs/statistics.md "The game budget"):
// a reserve for the confirmation (and, model-guided, one for the race of the model's
// proposals), most of the rest for phase 1, whose decisions build the constraints and the
// answer's shape, the remainder for phase 2; and for each phase the precision of its
// decisions, planned so that its games go where decisions are close.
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
};

class BudgetPlan {
 public:
  // `model_race`: the search ends with a race of the fitness model's proposals.
  BudgetPlan(const BudgetConfig& config, int opponents, int elements, bool model_race = false);

  int64_t total() const { return config_.games; }
  int opponents() const { return opponents_; }
  // Games kept for the confirmation until phases 1 and 2 are done.
  int64_t reserve() const;
  // Games kept for the model's race until phases 1 and 2 are done; 0 without one.
  int64_t race_reserve() const;
  // The games phases 1 and 2 may play together.
  int64_t search_games() const { return total() - reserve() - race_reserve(); }
  // Phase 1's share of search_games().
  int64_t phase1_games() const;

  // Phase 1's precision for the scan of the next element, with `used` games played and
  // `elements_left` scans to go (this one included): what is left, spread over them. `effort`,
  // once known, is what the scans so far played per new test, in units of tie_pairs.
  Precision Phase1(int64_t used, int elements_left, double effort = 0.0) const;
  // Phase 2's precision for a phase of `games` games.
  Precision Phase2(int64_t games) const;
  // The most games (all tests together) the race of the model's proposals may reach: what the
  // confirmation's reserve leaves. For a budget that grew from `grown_from` games, the race
  // and a new confirmation share the growth alone.
  int64_t RaceLimit(int64_t grown_from = 0) const;
  // The race's precision for `candidates` proposals with `games` games left for it.
  Precision Race(int64_t games, int candidates) const;
  // The confirmation's precision with `games` games left.
  Precision Confirmation(int64_t games) const;

  // Pairs a test may play at most: what the whole budget would buy it.
  int TestCap() const;

 private:
  BudgetConfig config_;
  int opponents_;
  int elements_;
  bool model_race_;
};

}  // namespace dca
