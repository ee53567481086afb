#include "bench/searches.h"

#include <algorithm>
#include <functional>
#include <set>
#include <stdexcept>
#include <vector>

#include "bench/budget.h"
#include "common/constraint.h"
#include "common/random.h"
#include "master/evaluation/local_evaluator.h"
#include "master/search/dca_search.h"
#include "master/search/ledger.h"
#include "master/search/phase2.h"
#include "master/search/propose.h"

namespace dca::bench {

namespace {

// The answer of phase 1 alone: its best test, or `start` if it published none.
DesignPoint Phase1Answer(const std::vector<TestRecord>& tests, const DesignPoint& start) {
  std::vector<TestRecord> phase1;
  for (const TestRecord& test : tests) {
    if (test.phase == 1) {
      phase1.push_back(test);
    }
  }
  const TestRecord* best = BestOfLatestPhase(phase1);
  return best ? best->design : start;
}

// Runs `search` over `games` within `budget` and reads its answer from what it
// published: the initial design point if not even its first test was complete.
SearchOutcome Budgeted(const Config& config, MatchRunner& games, int64_t budget,
                       const std::function<void(Evaluator&, TestCollector&)>& search) {
  BudgetedRunner runner(games, budget);
  LocalEvaluator evaluator(config, runner);
  TestCollector collector;
  SearchOutcome outcome;
  try {
    search(evaluator, collector);
  } catch (const BudgetExhausted&) {
    outcome.exhausted = true;
  }
  const std::vector<TestRecord> tests = collector.tests();
  const TestRecord* best = BestOfLatestPhase(tests);
  outcome.found = best ? best->design : config.initial;
  outcome.phase1_found = Phase1Answer(tests, config.initial);
  outcome.games = runner.games();
  outcome.tests = static_cast<int>(tests.size());
  outcome.records = tests;
  outcome.decisions = collector.decisions();
  outcome.weights = collector.weights();
  return outcome;
}

int64_t RequireBudget(int64_t budget, const char* search) {
  if (budget < 0) {
    throw std::invalid_argument(std::string(search) + " needs a game budget");
  }
  return budget;
}

}  // namespace

SearchOutcome RunDca(const Config& config, MatchRunner& runner, int64_t budget) {
  return Budgeted(config, runner, budget, [&](Evaluator& evaluator, TestCollector& collector) {
    RunDcaSearch(config, evaluator, collector);
  });
}

namespace {

// Every test's fitness is the design point's truth: no game, no error.
class ExactEvaluator : public Evaluator {
 public:
  explicit ExactEvaluator(const TruthOf& truth) : truth_(truth) {}
  Evaluation Evaluate(const EvaluationRequest& request) override {
    Evaluation evaluation;
    evaluation.fitness.goal_diff = truth_(request.design);
    return evaluation;
  }

 private:
  const TruthOf& truth_;
};

}  // namespace

SearchOutcome RunExactDca(const Config& config, const TruthOf& truth) {
  Config exact = config;
  exact.sequential.enabled = false;
  ExactEvaluator evaluator(truth);
  TestCollector collector;
  const TestRecord best = RunDcaSearch(exact, evaluator, collector);
  SearchOutcome outcome;
  outcome.found = best.design;
  outcome.phase1_found = Phase1Answer(collector.tests(), config.initial);
  outcome.tests = static_cast<int>(collector.tests().size());
  return outcome;
}

int GamesPerTest(int games, int min_tests, int64_t budget, int opponents) {
  const int64_t affordable = budget / (static_cast<int64_t>(min_tests) * opponents);
  return static_cast<int>(std::clamp<int64_t>(affordable, 2, games));
}

SearchOutcome RunAnnealing(const Config& config, MatchRunner& runner, int64_t budget) {
  RequireBudget(budget, "annealing");
  const int opponents = static_cast<int>(config.opponents.size());
  // As many tests as the paper's phase 2 (the start and 10 moves) at the least.
  const int games = GamesPerTest(config.phase2.games, config.phase2.tests + 1, budget, opponents);
  const int moves =
      std::max<int>(1, static_cast<int>(budget / (static_cast<int64_t>(games) * opponents)) - 1);
  const double t_start = config.phase2.t_start;
  const int n = static_cast<int>(config.elements.size());
  const int shift_at_start =
      config.phase2.max_shift_at_start > 0 ? config.phase2.max_shift_at_start : n - 1;
  return Budgeted(config, runner, budget, [&](Evaluator& evaluator, TestCollector& collector) {
    TestLedger recorder(evaluator, collector);
    // Phase 2 throughout, so BestOfLatestPhase compares all the tests (same games each).
    TestRecord current = recorder.Evaluate(2, config.initial, games, "initial design point");
    recorder.Publish(current);
    const ConstraintSet none;
    for (int k = 0; k < moves; ++k) {
      const double t = t_start * static_cast<double>(moves - k) / static_cast<double>(moves);
      const int index = recorder.next_index();
      Rng rng(HashSeed(Stream::kProposal, {config.seed, static_cast<uint64_t>(index)}));
      const std::optional<Move> move = Propose(
          current.design, none, MaxShift(shift_at_start, t, t_start),
          [&](const DesignPoint& d) { return recorder.WasEvaluated(d); }, rng);
      if (!move) {
        break;  // cannot happen without constraints, but Propose may say so
      }
      TestRecord candidate = recorder.Evaluate(2, move->result, games, move->Describe());
      const double p =
          AcceptanceProbability(current.fitness.goal_diff, candidate.fitness.goal_diff, t);
      candidate.temperature = t;
      candidate.acceptance = p;
      const bool accepted =
          UniformDraw(Stream::kAcceptance, {config.seed, static_cast<uint64_t>(index)}) < p;
      candidate.mark = accepted ? "a" : "r";
      recorder.Publish(candidate);
      if (accepted) {
        current = candidate;
      }
    }
  });
}

SearchOutcome RunRandomSearch(const Config& config, MatchRunner& runner, int64_t budget) {
  RequireBudget(budget, "random search");
  const int opponents = static_cast<int>(config.opponents.size());
  const int games = GamesPerTest(config.phase1.games, 20, budget, opponents);
  const int64_t candidates = budget / (static_cast<int64_t>(games) * opponents);
  return Budgeted(config, runner, budget, [&](Evaluator& evaluator, TestCollector& collector) {
    TestLedger recorder(evaluator, collector);
    // Its own stream of permutations: the run seed mixed with a tag no other draw uses.
    Rng rng(Mix64(config.seed ^ 0x72616e646f6dULL));  // "random"
    DesignPoint design = config.initial;
    for (int64_t c = 0; c < std::max<int64_t>(candidates, 1); ++c) {
      recorder.Publish(recorder.Evaluate(1, design, games, "candidate " + std::to_string(c)));
      std::vector<Element> order = config.elements;
      // A permutation not yet evaluated, while there are any (a small space can run out).
      for (int attempt = 0; attempt < 100; ++attempt) {
        for (size_t i = order.size(); i > 1; --i) {
          std::swap(order[i - 1], order[rng.NextBelow(i)]);
        }
        if (!recorder.WasEvaluated(DesignPoint(order))) {
          break;
        }
      }
      design = DesignPoint(order);
    }
  });
}

}  // namespace dca::bench
