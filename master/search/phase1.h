// Phase 1 of DCA: hill climbing by insertion sort with the "iteration convexity" stop, inducing
// ranking constraints from the peak's neighbours (DESIGN.md gives the exact pseudo-code).
#pragma once

#include "common/config.h"
#include "common/constraint.h"
#include "master/search/budget.h"
#include "master/search/judge.h"
#include "master/search/ledger.h"

namespace dca {

struct Phase1Result {
  TestRecord best;  // the current design point X at the end of the phase
  ConstraintSet constraints;
  bool budget_spent = false;  // the ledger's limit ended the phase before its last scan
};

// With a `plan` (a game budget) each scan's decisions get the plan's precision and a test may
// play as many games as its decisions need; without, every test is capped by the config.
Phase1Result RunPhase1(const Phase1Config& config, const DesignPoint& initial, TestLedger& ledger,
                       Judge& judge, const BudgetPlan* plan = nullptr);

}  // namespace dca
