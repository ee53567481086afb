#include "common/statistics.h"

#include <cmath>
#include <stdexcept>

#include <gtest/gtest.h>

namespace dca {
namespace {

TEST(RunningStats, MatchesHandComputedValues) {
  // Goal differences -4, -2, -6, -3, -5: mean -4, squared deviations 0+4+4+1+1 = 10,
  // sample variance 10/4 = 2.5, standard error sqrt(2.5/5) = sqrt(0.5).
  RunningStats s;
  for (double x : {-4.0, -2.0, -6.0, -3.0, -5.0}) {
    s.Add(x);
  }
  EXPECT_EQ(s.count(), 5);
  EXPECT_DOUBLE_EQ(s.mean(), -4.0);
  EXPECT_DOUBLE_EQ(s.variance(), 2.5);
  EXPECT_DOUBLE_EQ(s.std_error(), std::sqrt(0.5));
}

TEST(RunningStats, StableForLargeOffsets) {
  RunningStats s;
  for (double x : {1e9 + 4, 1e9 + 7, 1e9 + 13, 1e9 + 16}) {
    s.Add(x);
  }
  EXPECT_DOUBLE_EQ(s.mean(), 1e9 + 10);
  EXPECT_DOUBLE_EQ(s.variance(), 30.0);  // (36 + 9 + 9 + 36) / 3
}

TEST(RunningStats, MergeEqualsSequential) {
  RunningStats all, a, b;
  for (int i = 0; i < 100; ++i) {
    const double x = std::sin(i) * 3.0 - 1.0;
    all.Add(x);
    (i < 37 ? a : b).Add(x);
  }
  a.Merge(b);
  EXPECT_EQ(a.count(), all.count());
  EXPECT_NEAR(a.mean(), all.mean(), 1e-12);
  EXPECT_NEAR(a.variance(), all.variance(), 1e-12);
}

TEST(RunningStats, FewValuesHaveNoSpread) {
  RunningStats s;
  EXPECT_EQ(s.std_error(), 0.0);
  s.Add(3.0);
  EXPECT_EQ(s.variance(), 0.0);
  EXPECT_EQ(s.std_error(), 0.0);
}

TEST(Points, WinDrawLoss) {
  EXPECT_EQ(PointsFor(2, 1), 3);
  EXPECT_EQ(PointsFor(1, 1), 1);
  EXPECT_EQ(PointsFor(0, 4), 0);
  OpponentResult r;
  r.AddGame(2, 1);
  r.AddGame(1, 1);
  r.AddGame(0, 4);
  EXPECT_EQ(r.wins, 1);
  EXPECT_EQ(r.draws, 1);
  EXPECT_EQ(r.losses, 1);
  EXPECT_DOUBLE_EQ(r.points.mean(), 4.0 / 3.0);
  EXPECT_DOUBLE_EQ(r.goal_diff.mean(), -1.0);
}

TEST(PoolFitness, WeightedMeanAndStandardError) {
  // Opponent A: diffs 0, 2 (mean 1, var 2, se 1); opponent B: diffs -3, -5, -4, -4
  // (mean -4, var 2/3, se sqrt(1/6)). Weights 1 and 3:
  // f = (1*1 + 3*-4) / 4 = -2.75; se = sqrt(1*1 + 9/6) / 4 = sqrt(2.5) / 4.
  OpponentResult a, b;
  a.AddGame(1, 1);
  a.AddGame(3, 1);
  for (int against : {3, 5, 4, 4}) {
    b.AddGame(0, against);
  }
  const Fitness f = PoolFitness({a, b}, {1.0, 3.0});
  EXPECT_DOUBLE_EQ(f.goal_diff, -2.75);
  EXPECT_DOUBLE_EQ(f.std_error, std::sqrt(2.5) / 4.0);
  EXPECT_EQ(f.games, 6);
  // Points: A 1 and 3 (mean 2), B all losses (0): (1*2 + 3*0) / 4 = 0.5.
  EXPECT_DOUBLE_EQ(f.points, 0.5);
}

TEST(PoolFitness, ZeroWeightOpponentIsIgnored) {
  OpponentResult a, empty;
  a.AddGame(2, 0);
  a.AddGame(0, 0);
  const Fitness f = PoolFitness({a, empty}, {1.0, 0.0});
  EXPECT_DOUBLE_EQ(f.goal_diff, 1.0);
  EXPECT_THROW(PoolFitness({a, empty}, {1.0, 1.0}), std::invalid_argument);
  EXPECT_THROW(PoolFitness({a}, {0.0}), std::invalid_argument);
  EXPECT_THROW(PoolFitness({a}, {-1.0}), std::invalid_argument);
}

TEST(Fitness, PointsBreakTies) {
  Fitness a{-3.0, 0.05, 0.4, 1000}, b{-3.0, 0.05, 0.5, 1000}, c{-2.9, 0.05, 0.0, 1000};
  EXPECT_TRUE(b.BetterThan(a));
  EXPECT_FALSE(a.BetterThan(b));
  EXPECT_TRUE(c.BetterThan(b));
  EXPECT_FALSE(a.BetterThan(a));
}

}  // namespace
}  // namespace dca
