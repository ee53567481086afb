#include "master/search/phase1.h"

#include <fstream>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "master/evaluation/table_evaluator.h"
#include "tests/support/recording.h"

namespace dca {
namespace {

using testing::FunctionEvaluator;
using testing::RecordingObserver;
using testing::SourcePath;

nlohmann::json PaperTables() {
  std::ifstream in(SourcePath("configs/paper_tables.json"));
  return nlohmann::json::parse(in);
}

Phase1Config PaperPhase1() {
  return {2000, 1000, 1.0};
}

// Phase 1 with the paper's fixed samples.
Phase1Result RunFixedPhase1(const Phase1Config& config, const DesignPoint& initial,
                            TestLedger& ledger) {
  Judge judge(SequentialConfig{}, config.threshold_se, ledger);
  return RunPhase1(config, initial, ledger, judge);
}

// The acceptance test of phase 1: the paper's own numbers as the oracle.
TEST(Phase1, ReplaysThePaperExactly) {
  const nlohmann::json paper = PaperTables();
  TableEvaluator evaluator(SourcePath("configs/paper_tables.json"));
  RecordingObserver observer;
  TestLedger ledger(evaluator, observer);
  const DesignPoint initial(paper["initial_assignment"].get<std::vector<Element>>());

  const Phase1Result result = RunFixedPhase1(PaperPhase1(), initial, ledger);

  const nlohmann::json& expected = paper["phase1"]["tests"];
  ASSERT_EQ(observer.tests.size(), expected.size());
  for (size_t i = 0; i < expected.size(); ++i) {
    SCOPED_TRACE("test " + std::to_string(i));
    EXPECT_EQ(observer.tests[i].index, expected[i]["test"].get<int>());
    EXPECT_EQ(observer.tests[i].design.order(),
              expected[i]["assignment"].get<std::vector<Element>>());
    EXPECT_EQ(observer.tests[i].fitness.goal_diff, expected[i]["goal_diff"].get<double>());
  }
  EXPECT_EQ(result.best.design.ToString(), "2 3 5 4 8 10 11 9 6 7");
  EXPECT_EQ(result.best.index, 34);

  std::vector<Constraint> expected_constraints;
  for (const auto& pair : paper["phase1"]["induced_constraints"]) {
    expected_constraints.push_back({pair[0].get<Element>(), pair[1].get<Element>()});
  }
  EXPECT_EQ(observer.AddedConstraints(), expected_constraints);
  EXPECT_EQ(result.constraints.all(), expected_constraints);
}

TEST(Phase1, ThePaperInducesTheFirstConstraintsFromTheRightTests) {
  TableEvaluator evaluator(SourcePath("configs/paper_tables.json"));
  RecordingObserver observer;
  TestLedger ledger(evaluator, observer);
  RunFixedPhase1(PaperPhase1(), DesignPoint({11, 2, 3, 10, 9, 6, 4, 5, 7, 8}), ledger);
  // rho(10) < rho(11) from tests 3 (better) and 2; rho(11) < rho(9) from tests 3 and 4.
  ASSERT_GE(observer.constraints.size(), 2u);
  EXPECT_EQ(observer.constraints[0].test_better, 3);
  EXPECT_EQ(observer.constraints[0].test_worse, 2);
  EXPECT_NEAR(observer.constraints[0].difference, 4.041 - 3.89289, 1e-12);
  EXPECT_EQ(observer.constraints[1].test_better, 3);
  EXPECT_EQ(observer.constraints[1].test_worse, 4);
}

TEST(Phase1, AHigherThresholdInducesFewerConstraints) {
  TableEvaluator evaluator(SourcePath("configs/paper_tables.json"));
  RecordingObserver observer;
  TestLedger ledger(evaluator, observer);
  // k = 2.5: |f5 - f3| = 0.077 < 2.5 * 0.0648, so rho(2) < rho(3) is no longer induced.
  const Phase1Result result =
      RunFixedPhase1({2000, 1000, 2.5}, DesignPoint({11, 2, 3, 10, 9, 6, 4, 5, 7, 8}), ledger);
  EXPECT_FALSE(result.constraints.Contains({2, 3}));
  EXPECT_TRUE(result.constraints.Contains({3, 10}));  // 0.353 > 2.5 * 0.066
  EXPECT_LT(result.constraints.size(), 12u);
}

// A landscape where the value of a design point is minus the number of pairs out of order
// relative to a target: the hill climb must sort into the target and never ask twice.
TEST(Phase1, SortsASmoothLandscapeWithoutRepeatingATest) {
  const std::vector<Element> target = {5, 4, 2, 3, 7, 6, 8, 10, 11, 9};
  auto inversions = [&](const DesignPoint& d) {
    int count = 0;
    for (size_t i = 0; i < target.size(); ++i) {
      for (size_t j = i + 1; j < target.size(); ++j) {
        count += d.rank_of(target[i]) > d.rank_of(target[j]);
      }
    }
    return -static_cast<double>(count);
  };
  FunctionEvaluator evaluator(inversions, 0.1);
  RecordingObserver observer;
  TestLedger ledger(evaluator, observer);
  const Phase1Result result =
      RunFixedPhase1({20, 10, 1.0}, DesignPoint({11, 2, 3, 10, 9, 6, 4, 5, 7, 8}), ledger);
  EXPECT_EQ(result.best.design.order(), target);
  for (const auto& [design, count] : evaluator.requests) {
    EXPECT_EQ(count, 1) << design.ToString();
  }
  EXPECT_EQ(observer.tests.front().fitness.games, 20);
  EXPECT_EQ(observer.tests.back().fitness.games, 10);
}

TEST(Phase1, OnlyAStrictlyBetterCandidateReplacesTheCurrentOne) {
  // A flat landscape: nothing is better, so the initial design point stays, the scans stop
  // at the first rank that is not a rise... and nothing is induced.
  FunctionEvaluator evaluator([](const DesignPoint&) { return -1.0; }, 0.1);
  RecordingObserver observer;
  TestLedger ledger(evaluator, observer);
  const DesignPoint initial({3, 2, 4});
  const Phase1Result result = RunFixedPhase1({20, 10, 1.0}, initial, ledger);
  EXPECT_EQ(result.best.design, initial);
  EXPECT_EQ(result.best.index, 0);
  EXPECT_TRUE(result.constraints.empty());
}

TEST(Phase1, StopsAtTheFirstDropAfterTheCurrentRank) {
  // Element 2 at rank 1; moving it to rank 2 is worse: the scan stops after one new test.
  FunctionEvaluator evaluator(
      [](const DesignPoint& d) { return d.rank_of(2) == 1 ? 0.0 : -1.0 * d.rank_of(2); }, 0.01);
  RecordingObserver observer;
  TestLedger ledger(evaluator, observer);
  RunFixedPhase1({20, 10, 1.0}, DesignPoint({2, 3, 4, 5}), ledger);
  ASSERT_GE(observer.tests.size(), 2u);
  EXPECT_EQ(observer.tests[1].design.ToString(), "3 2 4 5");
  // The next test already inserts 3 (rank 1 of 3 gives "3 2 4 5", known, then "2 3 4 5"...).
  ASSERT_GE(observer.constraints.size(), 1u);
  EXPECT_EQ(observer.constraints[0].constraint, (Constraint{2, 3}));
}

}  // namespace
}  // namespace dca
