// The surrogate: a statistical model of a RoboCup 2D game, for the demo, the tests and the
// search benchmarks. Per game the seed draws `player_types` heterogeneous type qualities
// (uniform on [0, 1]) shared by every candidate; the coach gives the best type to rank 1 of
// the design point, the next to rank 2, and so on. The team's strength is
//
//   Q = (sum_r w(role_r) q_r + sum_{r<s} c(role_r, role_s) q_r q_s) / Z,   Z = sum w + sum c+
//
// with q_r the r-th best quality, so Q <= 1. Each side's goals are Binomial(chances, p) with
// mean linear in Q (the opponent's GoalLine). Because goals are linear in Q and Q is linear
// in the first two moments of uniform order statistics, the expected goal difference of a
// design point is exact: Truth() computes it in closed form.
#pragma once

#include <cstdint>
#include <map>
#include <vector>

#include "common/config.h"
#include "common/match.h"

namespace dca {

// The calibrated landscape for the paper's elements 2..11 (see docs/configuration.md).
std::map<Element, double> DefaultRoleWeights();

struct StrengthRange {
  double lo = 0.0;
  double hi = 1.0;
};
// The smallest and largest strength any type draw can give; goal lines must stay within
// [0, chances] over it.
StrengthRange SurrogateStrengthRange(const SurrogateConfig& config);

class SurrogateModel {
 public:
  SurrogateModel(SurrogateConfig config, std::vector<OpponentConfig> opponents);

  // One game. Types come from job.seed; in-game noise from (job.seed, job.test), so the same
  // job always has the same outcome and different tests of one candidate get fresh noise.
  GameOutcome Play(const MatchJob& job) const;

  // One game of a team of fixed strength (a batch variant's surrogate.strength) against opponent
  // job.opponent; the design point plays no part. Noise as in Play.
  GameOutcome PlayAtStrength(const MatchJob& job, double strength) const;
  double TrueGoalDiffAtStrength(double strength, int opponent) const;

  // One game of a round robin among the opponents: opponent a = job.test against opponent
  // b = job.opponent, goals from a's side. Each plays at its surrogate.strength, and a's
  // expected goals are the mean of what a team of a's strength scores against b
  // (b.goals_for(s_a)) and what a scores against a team of b's strength (a.goals_against(s_b)),
  // so swapping a and b swaps the goals. Throws std::invalid_argument without the strengths.
  GameOutcome PlayDuel(const MatchJob& job) const;
  // Exact expected goal difference of opponent a against opponent b.
  double TrueDuelGoalDiff(int a, int b) const;

  // Exact expected strength E[Q] of a design point.
  double ExpectedStrength(const DesignPoint& design) const;
  // Exact expected goal difference against opponent o.
  double TrueGoalDiff(const DesignPoint& design, int opponent) const;
  // Exact weighted fitness over the pool (the opponents' weights).
  double TrueFitness(const DesignPoint& design) const;

  // The design point of highest true fitness, by exhaustive search over all permutations of
  // the role weights' elements (ties: the lexicographically smallest order).
  DesignPoint Optimum() const;

 private:
  SurrogateConfig config_;
  std::vector<OpponentConfig> opponents_;
  std::vector<Element> elements_;
  std::map<Element, int> element_index_;
  std::vector<double> weight_;                     // by element index
  std::vector<std::vector<double>> coupling_;      // by element index pair, symmetric
  double normaliser_ = 1.0;                        // Z
  std::vector<double> mean_quality_;               // E[q_r], r = 0..n-1
  std::vector<std::vector<double>> mean_product_;  // E[q_r q_s]
};

// MatchRunner over the model, for the in-process evaluator and the worker.
class SurrogateRunner : public MatchRunner {
 public:
  explicit SurrogateRunner(const SurrogateModel& model) : model_(model) {}
  GameOutcome Play(const MatchJob& job) override { return model_.Play(job); }

 private:
  const SurrogateModel& model_;
};

}  // namespace dca
