// Phase 2 of DCA: constraint satisfaction via annealing. Starts from the phase-1 best
// re-evaluated with more games, proposes constrained insertion moves and accepts them by the
// Metropolis rule on a linear temperature schedule.
#pragma once

#include <cstdint>

#include "common/config.h"
#include "master/search/judge.h"
#include "master/search/ledger.h"
#include "master/search/phase1.h"

namespace dca {

// Returns the best test of the phase (the re-evaluation of the phase-1 best if none beat it).
// With a `plan` (a game budget) the phase runs until the ledger's limit is spent, its
// decisions get the plan's precision, and the temperature falls from t_start to the config's
// last temperature as the phase's games are spent; without, it runs config.tests tests.
TestRecord RunPhase2(const Phase2Config& config, uint64_t run_seed, const Phase1Result& phase1,
                     TestLedger& ledger, Judge& judge, const BudgetPlan* plan = nullptr);

}  // namespace dca
