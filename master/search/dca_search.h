// Dynamic Constraint Annealing, both phases, as in the paper: what `dca-master run` searches.
// Knows nothing of sockets or SQL: games come from the evaluator, records go to the observer.
#pragma once

#include "common/config.h"
#include "master/evaluation/evaluator.h"
#include "master/search/records.h"

namespace dca {

// Runs phase 1 and, if enabled, phase 2; model-guided, races the fitness model's proposals;
// sequential, confirms the answer against test 0 (and, for a budget that grew, races and
// confirms again). Returns the answer.
TestRecord RunDcaSearch(const Config& config, Evaluator& evaluator, SearchObserver& observer);

}  // namespace dca
