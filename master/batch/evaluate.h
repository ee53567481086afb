// `dca-master evaluate`: plays every variant of the plan (EvaluatePlan) against the opponent
// pool on the workers, one test per variant, and stores each variant's weighted fitness as that
// test. Resumable like a search: stored variants are skipped, stored games reused.
#pragma once

#include <atomic>

#include "common/config.h"
#include "master/run.h"
#include "master/store/run_store.h"

namespace dca {

struct BatchSummary {
  int stored = 0;  // tests (variants, or teams of a tournament) in the store at the end
  int total = 0;   // tests the plan has
  bool already_finished = false;
  bool interrupted = false;  // stopped by `stop`; resumable
};

// Throws on failure (a different run in the store, a job failed for good, ...).
BatchSummary RunEvaluate(const Config& plan, RunStore& store, const RunOptions& options,
                         const std::atomic<bool>& stop);

}  // namespace dca
