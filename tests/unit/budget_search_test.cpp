// The search with a game budget (master/search/budget.h) and the confirmation of its answer
// against the initial design point, in process on the surrogate: the budget is never passed and
// mostly used, the same seed gives the same run, a budget too small for phase 1 ends with the
// best so far, and the answer is never one the games show worse than the start.
#include <gtest/gtest.h>

#include "common/surrogate.h"
#include "master/evaluation/local_evaluator.h"
#include "master/search/budget.h"
#include "master/search/dca_search.h"
#include "tests/support/recording.h"

namespace dca {
namespace {

using testing::CountingRunner;
using testing::RecordingObserver;
using testing::SourcePath;

Config BudgetedDemoConfig(uint64_t seed, int64_t budget) {
  Config config = LoadConfig(SourcePath("configs/demo.json"));
  config.seed = seed;
  config.sequential.enabled = true;
  config.budget.games = budget;
  return config;
}

struct Outcome {
  TestRecord best;
  std::vector<TestRecord> tests;
  int64_t games = 0;
};

Outcome Search(const Config& config) {
  const SurrogateModel model(config.surrogate, config.opponents);
  CountingRunner runner(model);
  LocalEvaluator evaluator(config, runner);
  RecordingObserver observer;
  Outcome outcome;
  outcome.best = RunDcaSearch(config, evaluator, observer);
  outcome.tests = observer.LatestTests();
  outcome.games = runner.games;
  return outcome;
}

TEST(BudgetPlan, ReservesTheConfirmationAndSpendsMostOfTheRestOnPhase1) {
  const BudgetPlan plan(BudgetConfig{100000}, 2, 10);
  EXPECT_EQ(plan.search_games() + plan.reserve(), 100000);
  EXPECT_GT(plan.reserve(), 0);
  EXPECT_GT(plan.phase1_games(), plan.search_games() / 2);
  EXPECT_LT(plan.phase1_games(), plan.search_games());
  // Less left means coarser decisions; the same games over fewer scans, finer ones.
  EXPECT_LT(plan.Phase1(plan.phase1_games() / 2, 10).tie_pairs, plan.Phase1(0, 10).tie_pairs);
  EXPECT_GT(plan.Phase1(plan.phase1_games() / 2, 5).tie_pairs,
            plan.Phase1(plan.phase1_games() / 2, 10).tie_pairs);
  for (const Precision& p : {plan.Phase1(0, 10), plan.Phase2(20000), plan.Confirmation(5000)}) {
    EXPECT_GE(p.tie_pairs, 10);
    EXPECT_GE(p.cap_pairs, p.tie_pairs);
  }
  EXPECT_EQ(plan.TestCap(), 50000);
}

TEST(BudgetSearch, NeverPlaysPastItsBudgetAndUsesMostOfIt) {
  for (const int64_t budget : {30000, 120000, 400000}) {
    for (const uint64_t seed : {1, 2}) {
      SCOPED_TRACE("budget " + std::to_string(budget) + ", seed " + std::to_string(seed));
      const Outcome outcome = Search(BudgetedDemoConfig(seed, budget));
      EXPECT_LE(outcome.games, budget);
      EXPECT_GE(outcome.games, budget * 8 / 10) << "a budget is there to be used";
      int64_t in_tests = 0;
      for (const TestRecord& test : outcome.tests) {
        in_tests += test.fitness.games;
      }
      EXPECT_EQ(in_tests, outcome.games) << "every game played belongs to a test";
      ASSERT_FALSE(outcome.tests.empty());
      EXPECT_EQ(outcome.tests.back().phase, kConfirmationPhase);
    }
  }
}

TEST(BudgetSearch, TheSameSeedAndBudgetGiveTheSameRun) {
  const Outcome a = Search(BudgetedDemoConfig(3, 80000));
  const Outcome b = Search(BudgetedDemoConfig(3, 80000));
  ASSERT_EQ(a.tests.size(), b.tests.size());
  for (size_t i = 0; i < a.tests.size(); ++i) {
    EXPECT_EQ(a.tests[i].design, b.tests[i].design) << "test " << i;
    EXPECT_EQ(a.tests[i].fitness.games, b.tests[i].fitness.games) << "test " << i;
    EXPECT_EQ(a.tests[i].fitness.goal_diff, b.tests[i].fitness.goal_diff) << "test " << i;
    EXPECT_EQ(a.tests[i].mark, b.tests[i].mark) << "test " << i;
  }
  EXPECT_EQ(a.best.index, b.best.index);
  EXPECT_EQ(a.games, b.games);
}

// 2,000 games cannot pay for phase 1 (the paper's plays 10 scans of about 5 tests): the search
// stops where the budget ends, skips phase 2 and answers with the best so far, confirmed or
// not, within the budget.
TEST(BudgetSearch, ABudgetTooSmallForPhase1EndsWithTheBestSoFar) {
  const Config config = BudgetedDemoConfig(1, 2000);
  const Outcome outcome = Search(config);
  EXPECT_LE(outcome.games, 2000);
  for (const TestRecord& test : outcome.tests) {
    EXPECT_NE(test.phase, 2) << "test " << test.index << ": phase 2 had no games to play";
  }
  const TestRecord* named = BestOfLatestPhase(outcome.tests);
  ASSERT_NE(named, nullptr);
  EXPECT_EQ(named->design, outcome.best.design);
}

// The initial design point is the optimum: every move is a step down, and a small budget makes
// the search take some of them by chance. The confirmation must hand back the start, or a
// design point the games cannot tell from it (within the benchmark's bound of 0.05 goals).
TEST(Confirmation, AnAnswerWorseThanTheStartIsNotReturned) {
  int steered = 0;
  for (const uint64_t seed : {1, 2, 3, 4, 5, 6}) {
    SCOPED_TRACE("seed " + std::to_string(seed));
    Config config = BudgetedDemoConfig(seed, 20000);
    const SurrogateModel model(config.surrogate, config.opponents);
    config.initial = model.Optimum();
    const Outcome outcome = Search(config);
    EXPECT_LE(outcome.games, 20000);
    const double loss = model.TrueFitness(config.initial) - model.TrueFitness(outcome.best.design);
    const TestRecord& confirmation = outcome.tests.back();
    if (confirmation.phase == kConfirmationPhase) {
      ++steered;  // the search ended elsewhere and had to be checked
      if (confirmation.mark == "*") {
        // Confirmed, or better by the paired mean when the games ran out: never worse than the
        // games of the confirmation can resolve (docs/statistics.md "The confirmation").
        EXPECT_LT(loss, 0.05) << outcome.best.design.ToString();
      } else {
        EXPECT_EQ(outcome.best.design, config.initial);
        EXPECT_EQ(outcome.best.index, 0);
      }
    } else {
      EXPECT_EQ(outcome.best.design, config.initial) << "nothing to confirm: the start";
    }
  }
  EXPECT_GT(steered, 0) << "no seed steered the search away from the optimum: the test is void";
}

}  // namespace
}  // namespace dca
