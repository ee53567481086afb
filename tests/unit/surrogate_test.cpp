#include "common/surrogate.h"

#include <algorithm>
#include <chrono>
#include <cmath>

#include <gtest/gtest.h>

#include "common/statistics.h"
#include "tests/support/recording.h"

namespace dca {
namespace {

using testing::SourcePath;

const Config& Demo() {
  static const Config config = LoadConfig(SourcePath("configs/demo.json"));
  return config;
}

OpponentResult Simulate(const SurrogateModel& model, const DesignPoint& design, int opponent,
                        int games, int64_t test) {
  OpponentResult result;
  for (int g = 0; g < games; ++g) {
    MatchJob job;
    job.test = test;
    job.opponent = opponent;
    job.game_index = g;
    job.seed = GameSeed(99, opponent, g);
    job.design = design;
    const GameOutcome o = model.Play(job);
    result.AddGame(o.goals_for, o.goals_against);
  }
  return result;
}

TEST(Surrogate, TruthAgreesWithALongSimulation) {
  const SurrogateModel model(Demo().surrogate, Demo().opponents);
  for (const DesignPoint& design : {Demo().initial, DesignPoint({5, 4, 2, 3, 7, 6, 8, 10, 11, 9}),
                                    DesignPoint({9, 11, 10, 8, 6, 7, 3, 2, 4, 5})}) {
    for (int o = 0; o < static_cast<int>(Demo().opponents.size()); ++o) {
      const OpponentResult r = Simulate(model, design, o, 100000, 1);
      EXPECT_NEAR(r.goal_diff.mean(), model.TrueGoalDiff(design, o), 4 * r.goal_diff.std_error())
          << design.ToString() << " vs " << Demo().opponents[o].name;
    }
  }
}

TEST(Surrogate, CalibratedLikeThePaper) {
  // The paper's initial order scores -4.17 against HELIOS2018 with a per-game sd near 2.
  const SurrogateModel model(Demo().surrogate, Demo().opponents);
  const int strongest = 0;
  ASSERT_EQ(Demo().opponents[strongest].name, "HELIOS2018");
  EXPECT_NEAR(model.TrueGoalDiff(Demo().initial, strongest), -4.2, 0.15);
  const OpponentResult r = Simulate(model, Demo().initial, strongest, 20000, 1);
  EXPECT_GT(r.goal_diff.stddev(), 1.8);
  EXPECT_LT(r.goal_diff.stddev(), 2.4);
}

TEST(Surrogate, SameJobSameOutcomeAndTypesSharedAcrossTests) {
  const SurrogateModel model(Demo().surrogate, Demo().opponents);
  MatchJob job;
  job.seed = GameSeed(5, 0, 17);
  job.design = Demo().initial;
  job.test = 3;
  const GameOutcome a = model.Play(job), b = model.Play(job);
  EXPECT_EQ(a.goals_for, b.goals_for);
  EXPECT_EQ(a.goals_against, b.goals_against);
  // Another test of the same candidate gets fresh in-game noise: over many games the outcomes
  // of test 3 and test 4 are not all equal.
  int differ = 0;
  for (int g = 0; g < 200; ++g) {
    job.seed = GameSeed(5, 0, g);
    job.test = 3;
    const GameOutcome x = model.Play(job);
    job.test = 4;
    const GameOutcome y = model.Play(job);
    differ += x.goals_against != y.goals_against;
  }
  EXPECT_GT(differ, 50);
}

TEST(Surrogate, OptimumOfTheDefaultLandscapeSortsRolesByWeight) {
  const SurrogateModel model(Demo().surrogate, Demo().opponents);
  const auto start = std::chrono::steady_clock::now();
  const DesignPoint best = model.Optimum();
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  std::printf("exhaustive optimum over 10! permutations took %.2f s\n", seconds);
  if (Demo().surrogate.interactions.empty()) {
    EXPECT_EQ(best.ToString(), "5 4 2 3 7 6 8 10 11 9");
  }
  EXPECT_GE(model.TrueFitness(best), model.TrueFitness(Demo().initial));
  EXPECT_GE(model.TrueFitness(best),
            model.TrueFitness(DesignPoint({5, 4, 2, 3, 7, 6, 8, 10, 11, 9})));
}

TEST(Surrogate, OptimumMatchesBruteForceWithInteractions) {
  SurrogateConfig config;
  config.player_types = 6;
  config.role_weights = {{1, 0.3}, {2, 0.9}, {3, 0.5}, {4, 0.6}, {5, 0.1}};
  config.interactions = {{1, 2, 0.8}, {3, 4, -0.7}, {2, 5, 0.4}};
  OpponentConfig opponent;
  opponent.surrogate.goals_for = {0.0, 2.0};
  opponent.surrogate.goals_against = {6.0, 0.5};
  const SurrogateModel model(config, {opponent});
  std::vector<Element> order = {1, 2, 3, 4, 5};
  DesignPoint best(order);
  do {
    if (model.TrueFitness(DesignPoint(order)) > model.TrueFitness(best)) {
      best = DesignPoint(order);
    }
  } while (std::next_permutation(order.begin(), order.end()));
  EXPECT_EQ(model.Optimum(), best);
}

TEST(Surrogate, StrengthRangeBoundsEveryDraw) {
  SurrogateConfig config;
  config.player_types = 4;
  config.role_weights = {{1, 1.0}, {2, 0.5}};
  config.interactions = {{1, 2, -0.5}};
  const StrengthRange range = SurrogateStrengthRange(config);
  EXPECT_DOUBLE_EQ(range.lo, -0.5 / 1.5);
  EXPECT_DOUBLE_EQ(range.hi, 1.5 / 1.5);
}

}  // namespace
}  // namespace dca
