// The outlier check of docs/protocol.md: each worker's games against the other workers' games
// of the same test and opponent.
#include "master/broker/outliers.h"

#include <cmath>
#include <random>

#include <gtest/gtest.h>

namespace dca {
namespace {

// Sums of `games` goal differences drawn around `mean` for one (test, opponent, worker).
WorkerGameSums Cell(int64_t test, int opponent, const std::string& worker, int games, double mean,
                    std::mt19937_64& random) {
  std::normal_distribution<double> goals(mean, 1.5);
  WorkerGameSums sums{test, opponent, worker, games, 0.0, 0.0};
  for (int g = 0; g < games; ++g) {
    const double x = std::round(goals(random));
    sums.sum += x;
    sums.sum_sq += x * x;
  }
  return sums;
}

TEST(Outliers, AWorkerWhoseGamesDriftFromTheOthersIsFlaggedAndHealthyOnesAreNot) {
  std::mt19937_64 random(11);
  std::vector<WorkerGameSums> sums;
  for (int64_t test = 0; test < 20; ++test) {
    const double level = -1.0 + 0.1 * static_cast<double>(test);  // tests differ; that is fine
    for (int opponent = 0; opponent < 2; ++opponent) {
      sums.push_back(Cell(test, opponent, "a", 10, level, random));
      sums.push_back(Cell(test, opponent, "b", 10, level, random));
      sums.push_back(Cell(test, opponent, "c", 10, level + 1.0, random));  // a goal better
    }
  }
  const std::vector<WorkerOutlier> outliers = FindOutliers(sums);
  ASSERT_EQ(outliers.size(), 3u);
  EXPECT_EQ(outliers[0].worker, "a");
  EXPECT_EQ(outliers[2].worker, "c");
  for (const WorkerOutlier& o : outliers) {
    EXPECT_EQ(o.games, 400);
    ASSERT_TRUE(o.z.has_value());
  }
  EXPECT_FALSE(outliers[0].flagged()) << *outliers[0].z;
  EXPECT_FALSE(outliers[1].flagged()) << *outliers[1].z;
  EXPECT_TRUE(outliers[2].flagged());
  EXPECT_GT(*outliers[2].z, kOutlierZ);
  EXPECT_NEAR(outliers[2].mean_residual, 1.0, 0.25);
  EXPECT_LT(outliers[0].mean_residual, 0.0) << "the others' mean includes the drifting worker";
}

TEST(Outliers, OnlyGamesOtherWorkersPlayedTooArePairedAndFewGamesAreNeverFlagged) {
  std::vector<WorkerGameSums> sums = {
      {0, 0, "alone", 50, 100.0, 400.0},  // no other worker played test 0: nothing to compare
      {1, 0, "a", 3, 9.0, 27.0},          // 3, 3, 3
      {1, 0, "b", 3, 0.0, 0.0},           // 0, 0, 0
  };
  const std::vector<WorkerOutlier> outliers = FindOutliers(sums);
  ASSERT_EQ(outliers.size(), 3u);
  EXPECT_EQ(outliers[1].worker, "alone");
  EXPECT_EQ(outliers[1].games, 0);
  EXPECT_FALSE(outliers[1].z);
  EXPECT_EQ(outliers[0].games, 3);
  EXPECT_DOUBLE_EQ(outliers[0].mean_residual, 3.0);
  EXPECT_FALSE(outliers[0].z) << "residuals without spread have no standard error";
  EXPECT_FALSE(outliers[0].flagged()) << "below kOutlierMinGames";
}

}  // namespace
}  // namespace dca
