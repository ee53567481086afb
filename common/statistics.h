// Fitness statistics: Welford running moments, per-opponent results and the weighted pool of
// DESIGN.md: f = sum(w m) / sum(w), se = sqrt(sum(w^2 se^2)) / sum(w).
#pragma once

#include <cstdint>
#include <vector>

namespace dca {

// Numerically stable running mean and variance (Welford 1962).
class RunningStats {
 public:
  void Add(double x);
  // The moments of `count` integers with this sum and sum of squares, as running totals keep
  // them (the run store's summaries): exact as long as count * sum_of_squares fits 64 bits.
  static RunningStats FromIntegerSums(int64_t count, int64_t sum, int64_t sum_of_squares);
  // Combines two independent samples (Chan et al.), so shards can be aggregated in any order.
  void Merge(const RunningStats& other);

  int64_t count() const { return count_; }
  double mean() const { return mean_; }
  // Sample variance (n - 1 in the denominator); 0 with fewer than two values.
  double variance() const;
  double stddev() const;
  // Standard error of the mean: stddev / sqrt(n); 0 with fewer than two values.
  double std_error() const;

 private:
  int64_t count_ = 0;
  double mean_ = 0.0;
  double m2_ = 0.0;
};

// Points of one game from the optimised team's side: win 3, draw 1, loss 0.
int PointsFor(int goals_for, int goals_against);

// All games of one design point against one opponent.
struct OpponentResult {
  RunningStats goal_diff;
  RunningStats points;
  int64_t wins = 0;
  int64_t draws = 0;
  int64_t losses = 0;

  void AddGame(int goals_for, int goals_against);
  void Merge(const OpponentResult& other);
  // The result of games with these counts and goal differences summed and summed squared.
  static OpponentResult FromTotals(int64_t wins, int64_t draws, int64_t losses,
                                   int64_t goal_diff_sum, int64_t goal_diff_squares);
  int64_t games() const { return goal_diff.count(); }
};

// The fitness of one test: what the search compares.
struct Fitness {
  double goal_diff = 0.0;  // weighted mean goal difference
  double std_error = 0.0;  // its standard error
  double points = 0.0;     // weighted mean points per game, the tie-breaker
  int64_t games = 0;       // games played, all opponents together

  // Higher goal difference wins; equal goal differences are decided by points.
  bool BetterThan(const Fitness& other) const {
    if (goal_diff != other.goal_diff) {
      return goal_diff > other.goal_diff;
    }
    return points > other.points;
  }
};

// Pools per-opponent results with weights. Throws std::invalid_argument if the sizes differ,
// a weight is negative, all weights are zero, or an opponent with positive weight has no game.
Fitness PoolFitness(const std::vector<OpponentResult>& results, const std::vector<double>& weights);

// The score of each game index: sum_o w_o x_o / sum_o w_o over the opponents of positive weight,
// from each opponent's goal difference by game index (by_opponent[o][g]; NaN for a game that is
// missing, and then the score is NaN). The mean of the scores is the pooled fitness.
std::vector<double> WeightedGameScores(const std::vector<std::vector<double>>& by_opponent,
                                       const std::vector<double>& weights);

}  // namespace dca
