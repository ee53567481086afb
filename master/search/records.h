// What the search decides, as records: every test it evaluated and every constraint it
// induced. The store persists them; the query commands print them.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "common/constraint.h"
#include "common/design_point.h"
#include "common/statistics.h"

namespace dca {

// Phase 1 is hill climbing (test 0 is the initial design point); phase 2 is annealing
// (its first test is the re-evaluation of the phase-1 best); phase 3, in a sequential search,
// is the confirmation of the answer against test 0.
inline constexpr int kConfirmationPhase = 3;
// The one-sided error rate of the confirmation: P(confirmed | no better than test 0).
inline constexpr double kConfirmationAlpha = 0.01;

struct TestRecord {
  int index = 0;
  int phase = 1;
  DesignPoint design;
  Fitness fitness;
  std::optional<double> temperature;  // phase 2 annealing tests only
  std::optional<double> acceptance;   // P of accepting the candidate
  std::string mark;                   // "*", "a", "r" in phase 2; "*" for a new phase-1 best
  std::string note;                   // why it was evaluated, e.g. "insert 11 at rank 4"
  // Why its games stopped where they did, with sequential stopping: "first stage", or the
  // decision that asked for its last stage, e.g. "beats 3 (sprt)". Empty for a test that
  // played its phase's full game count, as in the paper.
  std::string stopped;
};

// Opponent weights that came into force during a run with dynamic Nash weights
// (docs/evaluation.md "Dynamic Nash weights"): number 0 is the opponents' round robin alone,
// each later one the meta-game with the row of test `best`, the search's new best. The tests
// from `from_test` on were published, and so decided, under them until the next weights; every
// test's fitness is under the latest.
struct WeightsRecord {
  int number = 0;
  int best = -1;                // the test whose row the weights were solved with; -1 for number 0
  int phase = 1;                // the phase of that test
  int from_test = 0;            // the first test published under them
  std::vector<double> weights;  // one per opponent, in config order, summing to 1
  double team_share = 0.0;      // the equilibrium's weight of the team itself
  bool team_dominates = false;  // the team lost to no opponent (DynamicNashWeights)
};

// The search's answer among `tests` (in index order), as RunDcaSearch returns it: the best
// test of the latest phase (phase 2 re-evaluates with more games, so a phase-1 number is never
// compared with a phase-2 one). In a phase of fixed-sample tests that is the highest fitness; in
// a sequential phase, whose means rest on unequal game counts, it is the last test its
// decisions settled as a new best, marked "*" (or the phase's first test). The confirmation
// phase's test is the answer when it is marked "*", else test 0 is. nullptr when there are no
// tests.
inline const TestRecord* BestOfLatestPhase(const std::vector<TestRecord>& tests) {
  if (tests.empty()) {
    return nullptr;
  }
  int phase = 0;
  bool sequential = false;
  for (const TestRecord& test : tests) {
    if (test.phase > phase) {
      phase = test.phase;
      sequential = false;
    }
    sequential = sequential || (test.phase == phase && !test.stopped.empty());
  }
  const TestRecord* best = nullptr;
  if (phase == kConfirmationPhase && tests.back().mark != "*") {
    return &tests.front();
  }
  for (const TestRecord& test : tests) {
    if (test.phase != phase) {
      continue;
    }
    if (!best || (sequential ? test.mark == "*" : test.fitness.BetterThan(best->fitness))) {
      best = &test;
    }
  }
  return best;
}

// rho(constraint.before) < rho(constraint.after), induced by comparing two tests.
struct InducedConstraint {
  Constraint constraint;
  int test_better = 0;  // the test whose order the constraint keeps
  int test_worse = 0;
  double difference = 0.0;  // f(better) - f(worse), > 0
  double threshold = 0.0;   // k * max(se_better, se_worse) that it exceeded
  bool added = true;        // false if the set already had it (or its reverse)
};

// One question a sequential search settled: is the mean of the paired differences
// x_g(a) - x_g(b) above `threshold`? For analysis (the search benchmark); not stored.
struct DecisionRecord {
  std::string kind;  // "compare", "beats", "differ", "accepts", "confirms"
  int a = 0;
  int b = 0;
  double threshold = 0.0;
  bool above = false;
  bool settled = false;  // by the sequential test, not by reaching the games' cap
  int pairs = 0;         // game indices the answer rests on
  double mean = 0.0;     // of the paired differences
  int64_t games = 0;     // games the decision played, both tests, every opponent
};

// Receives the search's records as they happen.
class SearchObserver {
 public:
  virtual ~SearchObserver() = default;
  virtual void OnTest(const TestRecord& test) = 0;
  virtual void OnConstraint(const InducedConstraint& constraint) = 0;
  virtual void OnDecision(const DecisionRecord& decision) { (void)decision; }
  // New weights, and every published test re-scored under them from its games.
  virtual void OnWeights(const WeightsRecord& weights, const std::vector<TestRecord>& rescored) {
    (void)weights;
    for (const TestRecord& test : rescored) {
      OnTest(test);
    }
  }
  virtual void OnFinished(const TestRecord& best) = 0;
};

}  // namespace dca
