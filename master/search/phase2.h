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
TestRecord RunPhase2(const Phase2Config& config, uint64_t run_seed, const Phase1Result& phase1,
                     TestLedger& ledger, Judge& judge);

}  // namespace dca
