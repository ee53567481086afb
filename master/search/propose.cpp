#include "master/search/propose.h"

#include <algorithm>
#include <cmath>
#include <set>
#include <vector>

namespace dca {

std::string Move::Describe() const {
  return "move " + std::to_string(element) + " from rank " + std::to_string(from_rank) + " to " +
         std::to_string(to_rank);
}

int MaxShift(int shift_at_start, double t, double t_start) {
  const int shift = static_cast<int>(std::lround(shift_at_start * t / t_start));
  return std::clamp(shift, 1, shift_at_start);
}

std::optional<Move> Propose(const DesignPoint& current, const ConstraintSet& constraints,
                            int max_shift,
                            const std::function<bool(const DesignPoint&)>& was_evaluated,
                            Rng& rng) {
  const int current_violations = constraints.ViolationsOf(current);
  const int n = static_cast<int>(current.size());

  // Tiers of preference; within a tier, moves in a fixed order so the draw is reproducible.
  // Tier = 4 * evaluated + 2 * beyond the shift limit + neutral.
  std::vector<std::vector<Move>> tiers(8);
  std::set<DesignPoint> seen;
  for (Element e : current.order()) {
    const int from = current.rank_of(e);
    for (int to = 1; to <= n; ++to) {
      if (to == from) {
        continue;
      }
      Move move{e, from, to, current.WithMoved(e, to), 0};
      if (!seen.insert(move.result).second) {
        continue;  // an adjacent swap is reachable by moving either element
      }
      move.violations = constraints.ViolationsOf(move.result);
      if (move.violations > current_violations) {
        continue;
      }
      const int tier = 4 * was_evaluated(move.result) + 2 * (std::abs(to - from) > max_shift) +
                       (move.violations == current_violations);
      tiers[tier].push_back(std::move(move));
    }
  }
  // A repair tier outranks the neutral tier of the same kind: tiers are ordered
  // (unevaluated, within) repair, neutral; (unevaluated, beyond) repair, neutral; ...
  for (std::vector<Move>& tier : tiers) {
    if (!tier.empty()) {
      return tier[rng.NextBelow(tier.size())];
    }
  }
  return std::nullopt;
}

}  // namespace dca
