// The searches the efficiency benchmark compares, each run in process on a landscape's games (a
// MatchRunner: the surrogate's or a game program's) within a game budget. Every one answers with
// the best test it has published when it ends or its budget runs out (BestOfLatestPhase), so a
// truncated run answers as the finished one would.
#pragma once

#include <cstdint>
#include <functional>

#include "common/config.h"
#include "common/design_point.h"
#include "common/match.h"
#include "master/search/records.h"

namespace dca::bench {

struct SearchOutcome {
  DesignPoint found;
  DesignPoint phase1_found;  // the answer of phase 1 alone
  int64_t games = 0;         // games played, counted at the runner
  int tests = 0;             // tests published
  bool exhausted = false;    // stopped by the budget rather than by its own end
  // What it did, for --decisions: its tests (by index) and its sequential decisions.
  std::vector<TestRecord> records;
  std::vector<DecisionRecord> decisions;
  std::vector<WeightsRecord> weights;  // dynamic Nash weights: each that came into force
};

// RunDcaSearch of master/search with `config` (its search section picks paper-faithful,
// sequential or phase 1 alone). budget < 0: unlimited.
SearchOutcome RunDca(const Config& config, MatchRunner& runner, int64_t budget);

// A design point's exact expected weighted goal difference (Landscape::Truth).
using TruthOf = std::function<double(const DesignPoint&)>;

// RunDcaSearch of master/search driven by the exact fitness: every test's fitness is `truth`
// with no error and no game is played, so every decision is right. `config`'s
// search section picks the moves (a sequential section is read as its paper-faithful
// counterpart: with exact fitness there is nothing to stop early). Its share is the ceiling of
// the search's moves.
SearchOutcome RunExactDca(const Config& config, const TruthOf& truth);

// Games per test for a budgeted baseline: `games` unless the budget would then allow fewer
// than `min_tests` tests, else as many as allow exactly that (at least 2).
int GamesPerTest(int games, int min_tests, int64_t budget, int opponents);

// Simulated annealing over insertion moves, no constraints: starts at config.initial, proposes
// with master/search's Propose (an empty ConstraintSet, so every move is admissible) and
// accepts by AcceptanceProbability, at the paper's phase-2 games per test and t_start; the
// temperature falls linearly from t_start to t_start / moves over the moves the budget allows.
SearchOutcome RunAnnealing(const Config& config, MatchRunner& runner, int64_t budget);

// Random search: config.initial, then uniformly random permutations, each with the paper's
// phase-1 games per test; answers with the best observed.
SearchOutcome RunRandomSearch(const Config& config, MatchRunner& runner, int64_t budget);

}  // namespace dca::bench
