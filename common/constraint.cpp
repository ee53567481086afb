#include "common/constraint.h"

namespace dca {

bool ConstraintSet::Add(Constraint constraint) {
  if (set_.contains(constraint) || set_.contains({constraint.after, constraint.before})) {
    return false;
  }
  set_.insert(constraint);
  in_order_.push_back(constraint);
  return true;
}

int ConstraintSet::ViolationsOf(const DesignPoint& point) const {
  int violations = 0;
  for (const Constraint& c : in_order_) {
    if (!c.SatisfiedBy(point)) {
      ++violations;
    }
  }
  return violations;
}

}  // namespace dca
