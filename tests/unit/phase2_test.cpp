#include "master/search/phase2.h"

#include <cmath>

#include <gtest/gtest.h>

#include "common/surrogate.h"
#include "master/evaluation/local_evaluator.h"
#include "master/search/dca_search.h"
#include "master/search/propose.h"
#include "tests/support/recording.h"

namespace dca {
namespace {

using testing::FunctionEvaluator;
using testing::RecordingObserver;
using testing::SourcePath;

TEST(Acceptance, MatchesThePapersTests39And45) {
  // Test 39: current -3.05126 (test 38), candidate -3.05799, T = 0.07.
  EXPECT_NEAR(AcceptanceProbability(-3.05126, -3.05799, 0.07), 0.90833, 5e-6);
  // Test 45: current -2.95471 (test 44), candidate -2.96470, T = 0.01.
  EXPECT_NEAR(AcceptanceProbability(-2.95471, -2.96470, 0.01), 0.36825, 5e-6);
  EXPECT_EQ(AcceptanceProbability(-3.1, -3.0, 0.05), 1.0);
  EXPECT_EQ(AcceptanceProbability(-3.0, -3.0, 0.05), 1.0);
}

TEST(Propose, ShiftShrinksWithTemperature) {
  EXPECT_EQ(MaxShift(9, 0.10, 0.10), 9);
  EXPECT_EQ(MaxShift(9, 0.05, 0.10), 5);  // 4.5 rounds away from zero
  EXPECT_EQ(MaxShift(9, 0.01, 0.10), 1);
  EXPECT_EQ(MaxShift(9, 0.001, 0.10), 1);
}

TEST(Propose, PrefersRepairsAndNeverRaisesViolations) {
  const DesignPoint x({2, 3, 5, 4, 8, 10, 11, 9, 6, 7});
  ConstraintSet constraints;
  for (Constraint c : {Constraint{6, 10}, Constraint{7, 10}, Constraint{2, 3}, Constraint{5, 4}}) {
    constraints.Add(c);
  }
  ASSERT_EQ(constraints.ViolationsOf(x), 2);
  for (uint64_t seed = 0; seed < 200; ++seed) {
    Rng rng(seed);
    const auto move = Propose(
        x, constraints, 9, [](const DesignPoint&) { return false; }, rng);
    ASSERT_TRUE(move);
    EXPECT_LT(constraints.ViolationsOf(move->result), 2) << move->Describe();
    EXPECT_EQ(move->violations, constraints.ViolationsOf(move->result));
  }
}

TEST(Propose, ExploresNeutralMovesWithinTheShiftWhenNothingRepairs) {
  const DesignPoint x({5, 4, 2, 3, 7, 6, 8, 10, 11, 9});
  ConstraintSet constraints;
  constraints.Add({5, 4});
  constraints.Add({10, 11});
  for (uint64_t seed = 0; seed < 200; ++seed) {
    Rng rng(seed);
    const auto move = Propose(
        x, constraints, 1, [](const DesignPoint&) { return false; }, rng);
    ASSERT_TRUE(move);
    EXPECT_EQ(move->violations, 0);
    EXPECT_EQ(std::abs(move->to_rank - move->from_rank), 1) << move->Describe();
  }
}

TEST(Propose, AvoidsEvaluatedCandidatesWhileOthersRemain) {
  const DesignPoint x({2, 3, 4});
  ConstraintSet none;
  // Neighbours of 2 3 4 by one insertion: 3 2 4, 3 4 2, 2 4 3, 4 2 3. All but 4 2 3 are known.
  const std::set<DesignPoint> evaluated = {DesignPoint({3, 2, 4}), DesignPoint({3, 4, 2}),
                                           DesignPoint({2, 4, 3})};
  auto was_evaluated = [&](const DesignPoint& d) { return evaluated.contains(d); };
  for (uint64_t seed = 0; seed < 50; ++seed) {
    Rng rng(seed);
    const auto move = Propose(x, none, 1, was_evaluated, rng);
    ASSERT_TRUE(move);
    EXPECT_EQ(move->result.ToString(), "4 2 3");  // beyond the shift, but not evaluated
  }
}

TEST(Propose, NothingWhenEveryMoveWouldViolateMore) {
  const DesignPoint x({2, 3, 4});
  ConstraintSet total;
  total.Add({2, 3});
  total.Add({3, 4});
  Rng rng(1);
  EXPECT_FALSE(Propose(
      x, total, 2, [](const DesignPoint&) { return false; }, rng));
}

Config SurrogateConfigForTests(uint64_t seed) {
  Config config = LoadConfig(SourcePath("configs/demo.json"));
  config.seed = seed;
  return config;
}

struct SearchRun {
  RecordingObserver observer;
  TestRecord best;
};

SearchRun RunOnSurrogate(const Config& config) {
  SurrogateModel model(config.surrogate, config.opponents);
  SurrogateRunner runner(model);
  LocalEvaluator evaluator(config, runner);
  SearchRun run;
  run.best = RunDcaSearch(config, evaluator, run.observer);
  return run;
}

TEST(Phase2, NoProposalRaisesTheViolationCount) {
  Config config = SurrogateConfigForTests(7);
  config.phase1.games = 200;
  config.phase2.games = config.phase2.reevaluate_games = 400;
  const SearchRun run = RunOnSurrogate(config);
  ConstraintSet constraints;
  for (const Constraint& c : run.observer.AddedConstraints()) {
    constraints.Add(c);
  }
  std::optional<TestRecord> current;
  int annealing_tests = 0;
  for (const TestRecord& t : run.observer.tests) {
    if (t.phase != 2) {
      continue;
    }
    if (!current) {  // the re-evaluation of the phase-1 best
      current = t;
      continue;
    }
    ++annealing_tests;
    EXPECT_LE(constraints.ViolationsOf(t.design), constraints.ViolationsOf(current->design))
        << "test " << t.index;
    ASSERT_TRUE(t.temperature && t.acceptance);
    EXPECT_NEAR(
        *t.acceptance,
        AcceptanceProbability(current->fitness.goal_diff, t.fitness.goal_diff, *t.temperature),
        1e-15);
    if (t.mark != "r") {
      current = t;
    }
  }
  EXPECT_EQ(annealing_tests, config.phase2.tests);
}

// status and the report name the best design point from the stored tests alone; it must be the
// one the search returns, although a phase-1 test (fewer games) may show a higher number.
TEST(Phase2, BestOfLatestPhaseIsWhatTheSearchReturns) {
  for (uint64_t seed : {1, 2, 3, 4, 5}) {
    Config config = SurrogateConfigForTests(seed);
    config.phase1.games = 100;
    config.phase2.games = config.phase2.reevaluate_games = 400;
    const SearchRun run = RunOnSurrogate(config);
    const TestRecord* best = BestOfLatestPhase(run.observer.tests);
    ASSERT_NE(best, nullptr);
    EXPECT_EQ(best->index, run.best.index) << "seed " << seed;
    EXPECT_EQ(best->phase, 2);
  }
  std::vector<TestRecord> tests(3);
  tests[0].fitness.goal_diff = 1.0;  // phase 1, the highest number
  tests[1].phase = tests[2].phase = 2;
  tests[1].index = 1;
  tests[1].fitness.goal_diff = -1.0;
  tests[2].index = 2;
  tests[2].fitness.goal_diff = -0.5;
  EXPECT_EQ(BestOfLatestPhase(tests)->index, 2);
  EXPECT_EQ(BestOfLatestPhase({}), nullptr);
}

TEST(Phase2, TemperaturesFollowTheLinearSchedule) {
  Config config = SurrogateConfigForTests(3);
  config.phase1.games = 100;
  config.phase2.games = config.phase2.reevaluate_games = 100;
  const SearchRun run = RunOnSurrogate(config);
  std::vector<double> temperatures;
  for (const TestRecord& t : run.observer.tests) {
    if (t.temperature) {
      temperatures.push_back(*t.temperature);
    }
  }
  ASSERT_EQ(temperatures.size(), 10u);
  for (size_t k = 0; k < temperatures.size(); ++k) {
    EXPECT_NEAR(temperatures[k], 0.10 - 0.01 * static_cast<double>(k), 1e-12);
  }
}

TEST(Phase2, SameSeedSameRun) {
  Config config = SurrogateConfigForTests(11);
  config.phase1.games = 300;
  config.phase2.games = config.phase2.reevaluate_games = 600;
  const SearchRun a = RunOnSurrogate(config);
  const SearchRun b = RunOnSurrogate(config);
  ASSERT_EQ(a.observer.tests.size(), b.observer.tests.size());
  for (size_t i = 0; i < a.observer.tests.size(); ++i) {
    EXPECT_EQ(a.observer.tests[i].design, b.observer.tests[i].design);
    EXPECT_EQ(a.observer.tests[i].fitness.goal_diff, b.observer.tests[i].fitness.goal_diff);
    EXPECT_EQ(a.observer.tests[i].mark, b.observer.tests[i].mark);
  }
  EXPECT_EQ(a.best.design, b.best.design);
  config.seed = 12;
  const SearchRun c = RunOnSurrogate(config);
  EXPECT_NE(a.observer.tests[0].fitness.goal_diff, c.observer.tests[0].fitness.goal_diff);
}

// With the paper's budgets on the default landscape, phase 2 should usually improve on the
// phase-1 best in true fitness. Measured: see the count printed below (docs/configuration.md).
TEST(Phase2, ImprovesOnPhase1InTrueFitnessInMostSeeds) {
  constexpr int kSeeds = 20;
  int improved = 0;
  for (int seed = 1; seed <= kSeeds; ++seed) {
    const Config config = SurrogateConfigForTests(static_cast<uint64_t>(seed));
    const SurrogateModel model(config.surrogate, config.opponents);
    const SearchRun run = RunOnSurrogate(config);
    const TestRecord* phase1_best = nullptr;
    for (const TestRecord& t : run.observer.tests) {
      if (t.phase == 2) {
        phase1_best = &t;  // the re-evaluation is the phase-1 best
        break;
      }
    }
    ASSERT_NE(phase1_best, nullptr);
    improved += model.TrueFitness(run.best.design) > model.TrueFitness(phase1_best->design);
  }
  std::printf("phase 2 improved the true fitness in %d of %d seeds\n", improved, kSeeds);
  EXPECT_GT(improved, kSeeds / 2);
}

}  // namespace
}  // namespace dca
