#include "common/surrogate.h"

#include <algorithm>
#include <cmath>
#include <functional>
#include <numeric>
#include <stdexcept>

#include "common/random.h"

namespace dca {

std::map<Element, double> DefaultRoleWeights() {
  // Calibrated so that the paper's initial order 11 2 3 10 9 6 4 5 7 8 is near -4.2 against the
  // default strongest opponent, and the best orders put defenders first (as the paper found).
  return {{2, 0.80}, {3, 0.75}, {4, 0.95}, {5, 1.00},  {6, 0.45},
          {7, 0.55}, {8, 0.40}, {9, 0.10}, {10, 0.20}, {11, 0.15}};
}

namespace {

double Normaliser(const SurrogateConfig& config) {
  double z = 0.0;
  for (const auto& [element, w] : config.role_weights) {
    z += w;
  }
  for (const Interaction& i : config.interactions) {
    z += std::max(i.weight, 0.0);
  }
  return z > 0.0 ? z : 1.0;
}

}  // namespace

StrengthRange SurrogateStrengthRange(const SurrogateConfig& config) {
  // Qualities lie in [0, 1] and role weights are >= 0, so the weakest draw is all zeros except
  // that negative interactions are largest in magnitude when both qualities are 1.
  double negative = 0.0, positive = 0.0;
  for (const auto& [element, w] : config.role_weights) {
    positive += w;
  }
  for (const Interaction& i : config.interactions) {
    (i.weight < 0.0 ? negative : positive) += i.weight;
  }
  const double z = Normaliser(config);
  return {negative / z, positive / z};
}

SurrogateModel::SurrogateModel(SurrogateConfig config, std::vector<OpponentConfig> opponents)
    : config_(std::move(config)), opponents_(std::move(opponents)) {
  for (const auto& [element, w] : config_.role_weights) {
    element_index_[element] = static_cast<int>(elements_.size());
    elements_.push_back(element);
    weight_.push_back(w);
  }
  const size_t n = elements_.size();
  if (n == 0 || config_.player_types < static_cast<int>(n)) {
    throw std::invalid_argument("surrogate: needs 1..player_types role weights");
  }
  coupling_.assign(n, std::vector<double>(n, 0.0));
  for (const Interaction& i : config_.interactions) {
    const int a = element_index_.at(i.a), b = element_index_.at(i.b);
    coupling_[a][b] += i.weight;
    coupling_[b][a] += i.weight;
  }
  normaliser_ = Normaliser(config_);

  // Moments of uniform order statistics: with m types, the r-th best (r = 1..) is
  // U_(k) for k = m + 1 - r, and E[U_(k)] = k / (m + 1), E[U_(j) U_(k)] = j (k + 1) / ((m + 1)
  // (m + 2)) for j <= k.
  const double m = config_.player_types;
  mean_quality_.resize(n);
  mean_product_.assign(n, std::vector<double>(n, 0.0));
  for (size_t r = 0; r < n; ++r) {
    const double k = m - static_cast<double>(r);
    mean_quality_[r] = k / (m + 1.0);
    for (size_t s = 0; s < n; ++s) {
      const double j = std::min(k, m - static_cast<double>(s));
      const double kk = std::max(k, m - static_cast<double>(s));
      mean_product_[r][s] = j * (kk + 1.0) / ((m + 1.0) * (m + 2.0));
    }
  }
}

GameOutcome SurrogateModel::Play(const MatchJob& job) const {
  // The seed alone fixes the types, as player::random_seed does in rcssserver.
  Rng types(job.seed);
  std::vector<double> quality(config_.player_types);
  for (double& q : quality) {
    q = types.NextDouble();
  }
  std::sort(quality.begin(), quality.end(), std::greater<>());

  const std::vector<Element>& order = job.design.order();
  double strength = 0.0;
  for (size_t r = 0; r < order.size(); ++r) {
    const int a = element_index_.at(order[r]);
    strength += weight_[a] * quality[r];
    for (size_t s = r + 1; s < order.size(); ++s) {
      strength += coupling_[a][element_index_.at(order[s])] * quality[r] * quality[s];
    }
  }
  return PlayAtStrength(job, strength / normaliser_);
}

GameOutcome SurrogateModel::PlayAtStrength(const MatchJob& job, double strength) const {
  const SurrogateOpponent& opponent = opponents_.at(job.opponent).surrogate;
  const double chances = config_.chances;
  Rng noise(HashSeed(Stream::kGoals, {job.seed, static_cast<uint64_t>(job.test)}));
  GameOutcome outcome;
  outcome.goals_for = noise.Binomial(config_.chances, opponent.goals_for.At(strength) / chances);
  outcome.goals_against =
      noise.Binomial(config_.chances, opponent.goals_against.At(strength) / chances);
  outcome.duration_s = config_.game_seconds;
  return outcome;
}

double SurrogateModel::TrueGoalDiffAtStrength(double strength, int opponent) const {
  const SurrogateOpponent& o = opponents_.at(opponent).surrogate;
  return o.goals_for.At(strength) - o.goals_against.At(strength);
}

namespace {

// Expected goals of opponent a against opponent b in a duel (see PlayDuel).
double DuelGoals(const SurrogateOpponent& a, const SurrogateOpponent& b) {
  return (b.goals_for.At(*a.strength) + a.goals_against.At(*b.strength)) / 2.0;
}

void RequireStrengths(const SurrogateOpponent& a, const SurrogateOpponent& b) {
  if (!a.strength || !b.strength) {
    throw std::invalid_argument("a duel between two opponents needs both their surrogate.strength");
  }
}

}  // namespace

GameOutcome SurrogateModel::PlayDuel(const MatchJob& job) const {
  const SurrogateOpponent& a = opponents_.at(static_cast<size_t>(job.test)).surrogate;
  const SurrogateOpponent& b = opponents_.at(job.opponent).surrogate;
  RequireStrengths(a, b);
  const double chances = config_.chances;
  Rng noise(HashSeed(Stream::kGoals, {job.seed, static_cast<uint64_t>(job.test)}));
  GameOutcome outcome;
  outcome.goals_for = noise.Binomial(config_.chances, DuelGoals(a, b) / chances);
  outcome.goals_against = noise.Binomial(config_.chances, DuelGoals(b, a) / chances);
  outcome.duration_s = config_.game_seconds;
  return outcome;
}

double SurrogateModel::TrueDuelGoalDiff(int a, int b) const {
  const SurrogateOpponent& x = opponents_.at(a).surrogate;
  const SurrogateOpponent& y = opponents_.at(b).surrogate;
  RequireStrengths(x, y);
  return DuelGoals(x, y) - DuelGoals(y, x);
}

double SurrogateModel::ExpectedStrength(const DesignPoint& design) const {
  const std::vector<Element>& order = design.order();
  double strength = 0.0;
  for (size_t r = 0; r < order.size(); ++r) {
    const int a = element_index_.at(order[r]);
    strength += weight_[a] * mean_quality_[r];
    for (size_t s = r + 1; s < order.size(); ++s) {
      strength += coupling_[a][element_index_.at(order[s])] * mean_product_[r][s];
    }
  }
  return strength / normaliser_;
}

double SurrogateModel::TrueGoalDiff(const DesignPoint& design, int opponent) const {
  const SurrogateOpponent& o = opponents_.at(opponent).surrogate;
  const double q = ExpectedStrength(design);
  return o.goals_for.At(q) - o.goals_against.At(q);
}

double SurrogateModel::TrueFitness(const DesignPoint& design) const {
  double weighted = 0.0, total = 0.0;
  for (size_t o = 0; o < opponents_.size(); ++o) {
    weighted += opponents_[o].weight * TrueGoalDiff(design, static_cast<int>(o));
    total += opponents_[o].weight;
  }
  return weighted / total;
}

DesignPoint SurrogateModel::Optimum() const {
  // Fitness is affine in E[Q] with a slope of the same sign for every design point, so the
  // optimum maximises E[Q] (or minimises it if the pool's slope is negative).
  double slope = 0.0;
  for (const OpponentConfig& o : opponents_) {
    const auto& s = o.surrogate;
    slope += o.weight * ((s.goals_for.at_strongest - s.goals_for.at_weakest) -
                         (s.goals_against.at_strongest - s.goals_against.at_weakest));
  }
  const double sign = slope < 0.0 ? -1.0 : 1.0;

  // Depth-first over permutations in lexicographic order, adding each rank's contribution
  // incrementally; a strict comparison keeps the lexicographically smallest best order.
  const int n = static_cast<int>(elements_.size());
  std::vector<int> chosen(n), best(n);
  std::vector<bool> used(n, false);
  double best_value = -INFINITY;
  std::function<void(int, double)> extend = [&](int rank, double partial) {
    if (rank == n) {
      if (sign * partial > best_value) {
        best_value = sign * partial;
        best = chosen;
      }
      return;
    }
    for (int a = 0; a < n; ++a) {
      if (used[a]) {
        continue;
      }
      double add = weight_[a] * mean_quality_[rank];
      for (int s = 0; s < rank; ++s) {
        add += coupling_[chosen[s]][a] * mean_product_[s][rank];
      }
      used[a] = true;
      chosen[rank] = a;
      extend(rank + 1, partial + add);
      used[a] = false;
    }
  };
  extend(0, 0.0);

  std::vector<Element> order;
  for (int a : best) {
    order.push_back(elements_[a]);
  }
  return DesignPoint(std::move(order));
}

}  // namespace dca
