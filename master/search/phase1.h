// Phase 1 of DCA: hill climbing by insertion sort with the "iteration convexity" stop, inducing
// ranking constraints from the peak's neighbours (DESIGN.md gives the exact pseudo-code).
#pragma once

#include "common/config.h"
#include "common/constraint.h"
#include "master/search/judge.h"
#include "master/search/ledger.h"

namespace dca {

struct Phase1Result {
  TestRecord best;  // the current design point X at the end of the phase
  ConstraintSet constraints;
};

Phase1Result RunPhase1(const Phase1Config& config, const DesignPoint& initial, TestLedger& ledger,
                       Judge& judge);

}  // namespace dca
