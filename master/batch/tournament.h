// `dca-master tournament`: plays the round robin of the plan (TournamentPlan) among the
// opponents on the workers and stores every game; then one test per team with its record over
// all its games. Resumable: stored games are reused, never played again.
#pragma once

#include <atomic>

#include "common/config.h"
#include "master/batch/evaluate.h"
#include "master/run.h"
#include "master/store/run_store.h"

namespace dca {

// Throws on failure (a different run in the store, a job failed for good, ...).
BatchSummary RunTournament(const Config& plan, RunStore& store, const RunOptions& options,
                           const std::atomic<bool>& stop);

}  // namespace dca
