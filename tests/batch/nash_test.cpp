// Nash averaging: the max-entropy Nash equilibrium of antisymmetric payoff matrices whose
// equilibria are known in closed form (rock-paper-scissors, dominated teams, redundant copies,
// a transitive ranking), and, for random matrices, that the answer is an equilibrium with the
// odd support that generic antisymmetric matrices have. Dynamic Nash weights: the same with the
// optimised team's row added, on rock-paper-scissors with a fourth strategy.
#include "master/tournament/nash.h"
#include "master/tournament/dynamic_nash.h"

#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <numeric>
#include <random>

namespace dca {
namespace {

using Matrix = std::vector<std::vector<double>>;

constexpr double kTolerance = 1e-6;  // what docs/evaluation.md promises for the weights

double Sum(const std::vector<double>& v) {
  return std::accumulate(v.begin(), v.end(), 0.0);
}

// p^T A >= value - tol in every column: p is an equilibrium strategy.
void ExpectEquilibrium(const Matrix& a, const std::vector<double>& p) {
  ASSERT_EQ(p.size(), a.size());
  EXPECT_NEAR(Sum(p), 1.0, 1e-12);
  for (size_t j = 0; j < a.size(); ++j) {
    double column = 0.0;
    for (size_t i = 0; i < a.size(); ++i) {
      EXPECT_GE(p[i], 0.0);
      column += p[i] * a[i][j];
    }
    EXPECT_GE(column, -kTolerance) << "column " << j;
  }
}

// A random antisymmetric matrix with entries in [-scale, scale].
Matrix RandomAntisymmetric(size_t n, std::mt19937_64& rng, double scale) {
  std::uniform_real_distribution<double> u(-scale, scale);
  Matrix a(n, std::vector<double>(n, 0.0));
  for (size_t i = 0; i < n; ++i) {
    for (size_t j = i + 1; j < n; ++j) {
      a[i][j] = u(rng);
      a[j][i] = -a[i][j];
    }
  }
  return a;
}

TEST(Nash, RockPaperScissorsIsUniform) {
  const Matrix rps = {{0, -1, 1}, {1, 0, -1}, {-1, 1, 0}};
  const NashResult nash = MaxEntropyNash(rps);
  for (double w : nash.weights) {
    EXPECT_NEAR(w, 1.0 / 3.0, kTolerance);
  }
  EXPECT_NEAR(nash.value, 0.0, 1e-12);
  EXPECT_TRUE(nash.unique);
  EXPECT_NEAR(nash.entropy, std::log(3.0), 1e-9);
  for (double r : nash.rating) {
    EXPECT_NEAR(r, 0.0, kTolerance);  // every strategy ties the equilibrium
  }
}

TEST(Nash, ScaledRockPaperScissorsWeighsByTheCycle) {
  // Rock beats scissors by 2, paper beats rock by 1, scissors beat paper by 1: the unique
  // equilibrium is (1/4, 1/2, 1/4) (p_P = 2 p_R = 2 p_S from the indifference conditions).
  const Matrix a = {{0, -1, 2}, {1, 0, -1}, {-2, 1, 0}};
  const NashResult nash = MaxEntropyNash(a);
  EXPECT_NEAR(nash.weights[0], 0.25, kTolerance);
  EXPECT_NEAR(nash.weights[1], 0.50, kTolerance);
  EXPECT_NEAR(nash.weights[2], 0.25, kTolerance);
}

TEST(Nash, ADominatedTeamGetsZeroWeight) {
  // Rock-paper-scissors plus a fourth team that loses to everyone.
  const Matrix a = {{0, -1, 1, 1}, {1, 0, -1, 1}, {-1, 1, 0, 1}, {-1, -1, -1, 0}};
  const NashResult nash = MaxEntropyNash(a);
  EXPECT_EQ(nash.weights[3], 0.0);
  for (int i = 0; i < 3; ++i) {
    EXPECT_NEAR(nash.weights[i], 1.0 / 3.0, kTolerance);
  }
  EXPECT_LT(nash.rating[3], -0.5);  // it loses to the equilibrium by a clear margin
}

TEST(Nash, ATransitiveRankingPutsEverythingOnTheStrongest) {
  const Matrix a = {{0, -0.3, -1.2}, {0.3, 0, -0.4}, {1.2, 0.4, 0}};
  const NashResult nash = MaxEntropyNash(a);
  EXPECT_EQ(nash.weights[0], 0.0);
  EXPECT_EQ(nash.weights[1], 0.0);
  EXPECT_NEAR(nash.weights[2], 1.0, kTolerance);
}

TEST(Nash, IdenticalTwinsShareTheirWeight) {
  // Teams 0 and 1 draw each other and both beat team 2: every (x, 1 - x, 0) is an
  // equilibrium; the max-entropy one is (1/2, 1/2, 0).
  const Matrix a = {{0, 0, 1}, {0, 0, 1}, {-1, -1, 0}};
  const NashResult nash = MaxEntropyNash(a);
  EXPECT_FALSE(nash.unique);
  EXPECT_NEAR(nash.weights[0], 0.5, kTolerance);
  EXPECT_NEAR(nash.weights[1], 0.5, kTolerance);
  EXPECT_EQ(nash.weights[2], 0.0);
}

TEST(Nash, ARedundantCopySplitsItsStrategysWeight) {
  // Rock-paper-scissors with rock twice (Balduzzi et al.: Nash averaging is invariant to
  // redundant copies). The equilibria are (x, 1/3 - x, 1/3, 1/3); max entropy splits rock.
  const Matrix a = {{0, 0, -1, 1}, {0, 0, -1, 1}, {1, 1, 0, -1}, {-1, -1, 1, 0}};
  const NashResult nash = MaxEntropyNash(a);
  EXPECT_FALSE(nash.unique);
  EXPECT_NEAR(nash.weights[0], 1.0 / 6.0, kTolerance);
  EXPECT_NEAR(nash.weights[1], 1.0 / 6.0, kTolerance);
  EXPECT_NEAR(nash.weights[2], 1.0 / 3.0, kTolerance);
  EXPECT_NEAR(nash.weights[3], 1.0 / 3.0, kTolerance);
  EXPECT_GT(nash.iterations, 0);
}

TEST(Nash, AFaceOfEquilibriaGetsItsMaxEntropyPoint) {
  // Three identical teams and one they all beat: the equilibria are the triangle of mixtures
  // of 0, 1, 2; its max-entropy point is the centre. A 2-dimensional face, so Frank-Wolfe has
  // more than one direction to try.
  const Matrix a = {{0, 0, 0, 1}, {0, 0, 0, 2}, {0, 0, 0, 3}, {-1, -2, -3, 0}};
  const NashResult nash = MaxEntropyNash(a);
  for (int i = 0; i < 3; ++i) {
    EXPECT_NEAR(nash.weights[i], 1.0 / 3.0, kTolerance);
  }
  EXPECT_EQ(nash.weights[3], 0.0);
  EXPECT_LE(nash.gap, 1e-10);
}

TEST(Nash, SolvesTheAntisymmetricPartOfANoisyMatrix) {
  // M = A + a symmetric part (noise that two halves of a tournament disagree on): the solver
  // works on (M - M^T) / 2 = A, so the answer is that of A.
  const Matrix a = {{0, -1, 1}, {1, 0, -1}, {-1, 1, 0}};
  Matrix m = a;
  m[0][1] += 0.3;
  m[1][0] += 0.3;
  m[2][0] -= 0.1;
  m[0][2] -= 0.1;
  EXPECT_EQ(Antisymmetrise(m), a);
  const NashResult nash = MaxEntropyNash(m);
  for (double w : nash.weights) {
    EXPECT_NEAR(w, 1.0 / 3.0, kTolerance);
  }
}

TEST(Nash, RandomMatricesGiveAnEquilibriumWithAnOddSupport) {
  std::mt19937_64 rng(20180601);
  for (int trial = 0; trial < 40; ++trial) {
    const size_t n = 2 + static_cast<size_t>(trial % 9);
    const Matrix a = RandomAntisymmetric(n, rng, 3.0);
    const NashResult nash = MaxEntropyNash(a);
    SCOPED_TRACE("trial " + std::to_string(trial) + ", n = " + std::to_string(n));
    ExpectEquilibrium(a, nash.weights);
    EXPECT_NEAR(nash.value, 0.0, 1e-9);
    // Generic random matrices have one equilibrium (Kaplansky 1945: an odd-sized support).
    size_t support = 0;
    for (double w : nash.weights) {
      support += w > 0.0;
    }
    EXPECT_EQ(support % 2, 1u);
    for (double r : nash.rating) {
      EXPECT_LE(r, kTolerance);
    }
  }
}

TEST(Nash, RejectsMatricesThatAreNotSquareOrFinite) {
  EXPECT_THROW(MaxEntropyNash({}), std::invalid_argument);
  EXPECT_THROW(MaxEntropyNash({{0, 1}, {-1}}), std::invalid_argument);
  EXPECT_THROW(MaxEntropyNash({{0, NAN}, {0, 0}}), std::invalid_argument);
  const NashResult single = MaxEntropyNash({{0.0}});
  EXPECT_EQ(single.weights, std::vector<double>{1.0});
}

TEST(Nash, SolvesAFortyTeamTournamentQuickly) {
  std::mt19937_64 rng(7);
  const Matrix a = RandomAntisymmetric(40, rng, 5.0);
  const auto start = std::chrono::steady_clock::now();
  const NashResult nash = MaxEntropyNash(a);
  const double ms =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
  std::printf("40 teams: %d LPs, %d Frank-Wolfe iterations, %.2f ms\n", nash.linear_programs,
              nash.iterations, ms);
  ExpectEquilibrium(a, nash.weights);
  EXPECT_LT(ms, 5000.0);
}

// Rock (beats paper by 1), paper (beats scissors by 3), scissors (beats rock by 2): the cycle
// [[0, x, -y], [-x, 0, z], [y, -z, 0]] has the unique equilibrium (z, y, x) / (x + y + z), here
// (1/2, 1/3, 1/6). A fourth strategy loses to rock and paper by 1 and beats scissors by 0.5:
// the equilibrium beats it by (3 + 2 - 0.5) / 6 > 0, so it gets no weight.
const Matrix kRockPaperScissorsAndFourth = {
    {0, 1, -2, 1}, {-1, 0, 3, 1}, {2, -3, 0, -0.5}, {-1, -1, 0.5, 0}};

void ExpectWeights(const std::vector<double>& weights, const std::vector<double>& expected) {
  ASSERT_EQ(weights.size(), expected.size());
  for (size_t i = 0; i < expected.size(); ++i) {
    EXPECT_NEAR(weights[i], expected[i], kTolerance) << "opponent " << i;
  }
}

TEST(DynamicNash, WithoutTheTeamsRowTheRoundRobinsEquilibrium) {
  const MetaGameWeights alone = DynamicNashWeights(kRockPaperScissorsAndFourth, {});
  ExpectWeights(alone.opponents, {1.0 / 2, 1.0 / 3, 1.0 / 6, 0.0});
  EXPECT_EQ(alone.team_share, 0.0);
  EXPECT_FALSE(alone.team_dominates);
}

TEST(DynamicNash, ATeamThatPlaysLikePaperSharesPapersWeight) {
  // The team's row is paper's (and it draws with paper): twins, between which the max-entropy
  // equilibrium splits paper's 1/3. The opponents keep rock 1/2, paper 1/6, scissors 1/6 of the
  // whole, renormalised over their 5/6: (3/5, 1/5, 1/5, 0).
  const MetaGameWeights twins = DynamicNashWeights(kRockPaperScissorsAndFourth, {-1, 0, 3, 1});
  ExpectWeights(twins.opponents, {3.0 / 5, 1.0 / 5, 1.0 / 5, 0.0});
  EXPECT_NEAR(twins.team_share, 1.0 / 6, kTolerance);
  EXPECT_FALSE(twins.team_dominates);
}

TEST(DynamicNash, ATeamBeatenByTheEquilibriumChangesNothing) {
  const MetaGameWeights beaten = DynamicNashWeights(kRockPaperScissorsAndFourth, {-1, -1, -1, 2});
  ExpectWeights(beaten.opponents, {1.0 / 2, 1.0 / 3, 1.0 / 6, 0.0});
  EXPECT_NEAR(beaten.team_share, 0.0, kTolerance);
}

TEST(DynamicNash, ATeamThatLosesToNobodyLeavesTheRoundRobinsWeights) {
  const MetaGameWeights dominant = DynamicNashWeights(kRockPaperScissorsAndFourth, {1, 2, 0.5, 3});
  EXPECT_TRUE(dominant.team_dominates);
  EXPECT_NEAR(dominant.team_share, 1.0, kTolerance);
  ExpectWeights(dominant.opponents, {1.0 / 2, 1.0 / 3, 1.0 / 6, 0.0});
}

TEST(DynamicNash, RejectsARowOfTheWrongSize) {
  EXPECT_THROW(DynamicNashWeights(kRockPaperScissorsAndFourth, {1, 2}), std::invalid_argument);
}

}  // namespace
}  // namespace dca
