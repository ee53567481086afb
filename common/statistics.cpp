#include "common/statistics.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

namespace dca {

void RunningStats::Add(double x) {
  ++count_;
  const double delta = x - mean_;
  mean_ += delta / static_cast<double>(count_);
  m2_ += delta * (x - mean_);
}

RunningStats RunningStats::FromIntegerSums(int64_t count, int64_t sum, int64_t sum_of_squares) {
  RunningStats stats;
  if (count <= 0) {
    return stats;
  }
  stats.count_ = count;
  stats.mean_ = static_cast<double>(sum) / static_cast<double>(count);
  // m2 = sum((x - mean)^2) = (n * sum(x^2) - sum(x)^2) / n, whose numerator is an exact integer.
  int64_t n_squares = 0, sum_squared = 0;
  if (!__builtin_mul_overflow(count, sum_of_squares, &n_squares) &&
      !__builtin_mul_overflow(sum, sum, &sum_squared)) {
    stats.m2_ = static_cast<double>(n_squares - sum_squared) / static_cast<double>(count);
  } else {
    stats.m2_ = static_cast<double>(sum_of_squares) - static_cast<double>(sum) * stats.mean_;
  }
  return stats;
}

void RunningStats::Merge(const RunningStats& other) {
  if (other.count_ == 0) {
    return;
  }
  if (count_ == 0) {
    *this = other;
    return;
  }
  const double n_a = static_cast<double>(count_);
  const double n_b = static_cast<double>(other.count_);
  const double n = n_a + n_b;
  const double delta = other.mean_ - mean_;
  mean_ += delta * n_b / n;
  m2_ += other.m2_ + delta * delta * n_a * n_b / n;
  count_ += other.count_;
}

double RunningStats::variance() const {
  return count_ < 2 ? 0.0 : m2_ / static_cast<double>(count_ - 1);
}

double RunningStats::stddev() const {
  return std::sqrt(variance());
}

double RunningStats::std_error() const {
  return count_ < 2 ? 0.0 : stddev() / std::sqrt(static_cast<double>(count_));
}

int PointsFor(int goals_for, int goals_against) {
  if (goals_for > goals_against) {
    return 3;
  }
  return goals_for == goals_against ? 1 : 0;
}

void OpponentResult::AddGame(int goals_for, int goals_against) {
  goal_diff.Add(goals_for - goals_against);
  const int p = PointsFor(goals_for, goals_against);
  points.Add(p);
  wins += p == 3;
  draws += p == 1;
  losses += p == 0;
}

void OpponentResult::Merge(const OpponentResult& other) {
  goal_diff.Merge(other.goal_diff);
  points.Merge(other.points);
  wins += other.wins;
  draws += other.draws;
  losses += other.losses;
}

OpponentResult OpponentResult::FromTotals(int64_t wins, int64_t draws, int64_t losses,
                                          int64_t goal_diff_sum, int64_t goal_diff_squares) {
  OpponentResult result;
  const int64_t games = wins + draws + losses;
  result.goal_diff = RunningStats::FromIntegerSums(games, goal_diff_sum, goal_diff_squares);
  // Points are 3, 1 or 0: their sum is 3w + d, the sum of their squares 9w + d.
  result.points = RunningStats::FromIntegerSums(games, 3 * wins + draws, 9 * wins + draws);
  result.wins = wins;
  result.draws = draws;
  result.losses = losses;
  return result;
}

Fitness PoolFitness(const std::vector<OpponentResult>& results,
                    const std::vector<double>& weights) {
  if (results.size() != weights.size() || results.empty()) {
    throw std::invalid_argument("PoolFitness: " + std::to_string(results.size()) + " results for " +
                                std::to_string(weights.size()) + " weights");
  }
  double weight_sum = 0.0, mean = 0.0, variance = 0.0, points = 0.0;
  Fitness fitness;
  for (size_t o = 0; o < results.size(); ++o) {
    const double w = weights[o];
    if (w < 0.0) {
      throw std::invalid_argument("PoolFitness: negative weight for opponent " + std::to_string(o));
    }
    fitness.games += results[o].games();
    if (w == 0.0) {
      continue;
    }
    if (results[o].games() == 0) {
      throw std::invalid_argument("PoolFitness: no game against opponent " + std::to_string(o));
    }
    const double se = results[o].goal_diff.std_error();
    weight_sum += w;
    mean += w * results[o].goal_diff.mean();
    variance += w * w * se * se;
    points += w * results[o].points.mean();
  }
  if (weight_sum == 0.0) {
    throw std::invalid_argument("PoolFitness: all opponent weights are zero");
  }
  fitness.goal_diff = mean / weight_sum;
  fitness.std_error = std::sqrt(variance) / weight_sum;
  fitness.points = points / weight_sum;
  return fitness;
}

std::vector<double> WeightedGameScores(const std::vector<std::vector<double>>& by_opponent,
                                       const std::vector<double>& weights) {
  if (by_opponent.size() != weights.size()) {
    throw std::invalid_argument("WeightedGameScores: " + std::to_string(by_opponent.size()) +
                                " opponents for " + std::to_string(weights.size()) + " weights");
  }
  double total_weight = 0.0;
  size_t games = 0;
  for (size_t o = 0; o < weights.size(); ++o) {
    total_weight += std::max(weights[o], 0.0);
    games = std::max(games, by_opponent[o].size());
  }
  std::vector<double> scores(games, 0.0);
  for (size_t g = 0; g < games; ++g) {
    for (size_t o = 0; o < weights.size(); ++o) {
      if (weights[o] > 0.0) {
        scores[g] += g < by_opponent[o].size() ? weights[o] * by_opponent[o][g]
                                               : std::numeric_limits<double>::quiet_NaN();
      }
    }
    scores[g] /= total_weight;
  }
  return scores;
}

}  // namespace dca
