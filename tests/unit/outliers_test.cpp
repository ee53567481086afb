// The outlier check of docs/protocol.md: each worker's games against the other workers' games
// of the same test, opponent and common seed.
#include "master/broker/outliers.h"

#include <cmath>
#include <functional>
#include <random>

#include <gtest/gtest.h>

namespace dca {
namespace {

// Games of 20 tests x 2 opponents x 90 common seeds as common random numbers make them: each
// seed has an effect shared by every test's game of it, much larger than the rest of a game's
// noise. `worker_of` picks each game's worker (0, 1 or 2) and `bias` its shift in goals.
WorkerGames Played(const std::function<int(int test, int game, double seed_effect)>& worker_of,
                   const std::vector<double>& bias, uint64_t seed) {
  std::mt19937_64 random(seed);
  std::normal_distribution<double> seed_effect(0.0, 1.5), noise(0.0, 0.5);
  double effects[2][90];
  for (auto& opponent : effects) {
    for (double& e : opponent) {
      e = seed_effect(random);
    }
  }
  WorkerGames run;
  run.workers = {"a", "b", "c"};
  for (int64_t test = 0; test < 20; ++test) {
    const double level = -1.0 + 0.1 * static_cast<double>(test);  // tests differ; that is fine
    for (int opponent = 0; opponent < 2; ++opponent) {
      for (int game = 0; game < 90; ++game) {
        const double effect = effects[opponent][game];
        const int worker = worker_of(static_cast<int>(test), game, effect);
        const double goals = level + effect + noise(random) + bias[static_cast<size_t>(worker)];
        run.games.push_back({test, opponent, game, worker, static_cast<int>(std::lround(goals))});
      }
    }
  }
  return run;
}

// Each worker plays a share of every test, game by game, and of every seed over the tests.
int RoundRobin(int test, int game, double) {
  return (test + game) % 3;
}

TEST(Outliers, AWorkerWhoseGamesDriftFromTheOthersIsFlaggedAndHealthyOnesAreNot) {
  const std::vector<WorkerOutlier> outliers = FindOutliers(Played(RoundRobin, {0, 0, 1.0}, 11));
  ASSERT_EQ(outliers.size(), 3u);
  EXPECT_EQ(outliers[0].worker, "a");
  EXPECT_EQ(outliers[2].worker, "c");
  for (const WorkerOutlier& o : outliers) {
    EXPECT_EQ(o.games, 1200);
    EXPECT_EQ(o.seeds, 180);
    ASSERT_TRUE(o.z.has_value());
  }
  EXPECT_FALSE(outliers[0].flagged()) << *outliers[0].z;
  EXPECT_FALSE(outliers[1].flagged()) << *outliers[1].z;
  EXPECT_TRUE(outliers[2].flagged());
  EXPECT_GT(*outliers[2].z, kOutlierZ);
  EXPECT_NEAR(outliers[2].mean_residual, 1.0, 0.25);
}

// The false alarm of a run whose workers died and stopped: the games a worker ends up with are
// not a random sample of the seeds. Here worker a holds most of the luckiest seeds of every test.
// Its games are far above the others' games of the same tests, and a comparison within the test
// alone flags it; paired by seed they are in line.
TEST(Outliers, AWorkerHoldingTheLuckySeedsOfMostTestsIsNotFlagged) {
  const auto lucky = [](int test, int game, double effect) {
    return effect > 1.0 && (test + game) % 4 != 0 ? 0 : 1 + game % 2;
  };
  for (uint64_t seed : {1, 2, 3, 4, 5}) {
    const std::vector<WorkerOutlier> outliers = FindOutliers(Played(lucky, {0, 0, 0}, seed));
    for (const WorkerOutlier& o : outliers) {
      EXPECT_FALSE(o.flagged()) << "seed " << seed << ": " << o.worker << " z " << *o.z;
    }
  }
}

TEST(Outliers, OnlyGamesWhoseTestAndSeedOtherWorkersPlayedArePairedAndFewAreNeverFlagged) {
  WorkerGames run;
  run.workers = {"a", "alone", "b"};
  for (int game = 0; game < 5; ++game) {
    run.games.push_back({0, 0, game, 1, 7});  // no other worker played test 0
  }
  for (int game = 0; game < 3; ++game) {
    run.games.push_back({1, 0, game, 0, 3});
    run.games.push_back({2, 0, game, 2, 0});
    run.games.push_back({2, 0, game + 3, 0, 0});
    run.games.push_back({1, 0, game + 3, 2, 3});
  }
  const std::vector<WorkerOutlier> outliers = FindOutliers(run);
  ASSERT_EQ(outliers.size(), 3u);
  EXPECT_EQ(outliers[1].worker, "alone");
  EXPECT_EQ(outliers[1].games, 0);
  EXPECT_FALSE(outliers[1].z);
  // a's games of test 1 pair with b's of test 1 and, by seed, with b's and alone's of the
  // others: all in line.
  EXPECT_EQ(outliers[0].games, 6);
  EXPECT_DOUBLE_EQ(outliers[0].mean_residual, 0.0);
  EXPECT_FALSE(outliers[0].z) << "residuals without spread have no standard error";
  EXPECT_FALSE(outliers[0].flagged()) << "below kOutlierMinGames";
}

TEST(Outliers, TheStoredFormReadsBackTheSame) {
  const std::vector<WorkerOutlier> outliers = FindOutliers(Played(RoundRobin, {0, 0, 0.5}, 3));
  const std::vector<WorkerOutlier> back = OutliersFromJson(OutliersJson(outliers));
  ASSERT_EQ(back.size(), outliers.size());
  for (size_t i = 0; i < back.size(); ++i) {
    EXPECT_EQ(back[i].worker, outliers[i].worker);
    EXPECT_EQ(back[i].games, outliers[i].games);
    EXPECT_EQ(back[i].seeds, outliers[i].seeds);
    EXPECT_DOUBLE_EQ(back[i].mean_residual, outliers[i].mean_residual);
    EXPECT_EQ(back[i].z, outliers[i].z);
  }
}

}  // namespace
}  // namespace dca
