// Dynamic Constraint Annealing, both phases, as in the paper: what `dca-master run` searches.
// Knows nothing of sockets or SQL: games come from the evaluator, records go to the observer.
#pragma once

#include "common/config.h"
#include "master/evaluation/evaluator.h"
#include "master/search/records.h"

namespace dca {

// Runs phase 1 and, if enabled, phase 2; returns the best test of the last phase run.
TestRecord RunDcaSearch(const Config& config, Evaluator& evaluator, SearchObserver& observer);

}  // namespace dca
