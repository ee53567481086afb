// Ranking constraints rho(before) < rho(after): `before` should get a better player type than
// `after`. The set is what phase 1 induces and phase 2 tries to satisfy.
#pragma once

#include <set>
#include <vector>

#include "common/design_point.h"

namespace dca {

struct Constraint {
  Element before = 0;
  Element after = 0;

  bool SatisfiedBy(const DesignPoint& point) const {
    return point.rank_of(before) < point.rank_of(after);
  }
  friend auto operator<=>(const Constraint&, const Constraint&) = default;
};

class ConstraintSet {
 public:
  // Adds the constraint unless it (or its reverse) is already present; returns whether it was
  // added. A reverse constraint is refused because the set would then be unsatisfiable.
  bool Add(Constraint constraint);
  bool Contains(Constraint constraint) const { return set_.contains(constraint); }
  size_t size() const { return in_order_.size(); }
  bool empty() const { return in_order_.empty(); }
  // In the order they were added.
  const std::vector<Constraint>& all() const { return in_order_; }

  int ViolationsOf(const DesignPoint& point) const;

 private:
  std::set<Constraint> set_;
  std::vector<Constraint> in_order_;
};

}  // namespace dca
