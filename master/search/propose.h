// Phase 2's proposal: one insertion move (take an element out, put it at another rank) that
// never raises the number of violated constraints, prefers moves that lower it, explores
// neutral moves otherwise, avoids candidates already evaluated while others remain, and whose
// largest shift shrinks with the temperature.
#pragma once

#include <functional>
#include <optional>
#include <string>

#include "common/constraint.h"
#include "common/random.h"

namespace dca {

struct Move {
  Element element = 0;
  int from_rank = 0;
  int to_rank = 0;
  DesignPoint result;
  int violations = 0;
  std::string Describe() const;
};

// The largest |to_rank - from_rank| allowed at temperature t: shift_at_start at t_start,
// shrinking linearly with t, never below 1.
int MaxShift(int shift_at_start, double t, double t_start);

// Chooses the move with `rng` among the admissible ones, in this order of preference:
// unevaluated within the shift limit, unevaluated at any shift, evaluated within the limit,
// evaluated at any shift; in each, repairs (fewer violations) before neutral moves. Returns
// nullopt when no move keeps the violations from rising.
std::optional<Move> Propose(const DesignPoint& current, const ConstraintSet& constraints,
                            int max_shift,
                            const std::function<bool(const DesignPoint&)>& was_evaluated, Rng& rng);

}  // namespace dca
