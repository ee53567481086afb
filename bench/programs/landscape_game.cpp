// dca-bench-landscape-game: a game program of the process kind (docs/evaluation.md "Games from a
// program") whose landscapes lie outside an additive or pairwise model's class, for
// dca-bench-search and dca-bench-weights. It draws landscape `index` of `family` from `seed` and
// then answers dca's game requests (a tournament's too, in the intransitive family), and the
// benchmark's landscape requests ("describe", "truth" and "optimise", docs/evaluation.md
// "Landscapes for the search benchmark").
//
//   dca-bench-landscape-game --family triples|saturating|weakest-line|intransitive --seed S
//                            --index I [--elements N]
//
// The model. Elements 2..N+1 are the team's roles; a design point gives rank r (0-based) to its
// r-th role, and rank r brings quality x_r = 1 - r / (N - 1): 1 for the coach's first pick, 0 for
// the last. A family turns the roles' qualities into an attacking and a defending strength,
// each mapped onto [0, 1] over all design points (the smallest and largest by exhaustive
// search). Against opponent o a side's goals are Poisson with mean
//
//   goals_for = for_worst + (for_best - for_worst) g(attack) * e_for, likewise goals_against,
//
// g the identity except in the saturating family, and e_for, e_against the game's common "day
// form": uniform on [0, 2), mean 1, drawn from the request's seed alone, so every candidate's
// game of one index shares it (common random numbers), while the Poisson draws take fresh
// noise from (seed, test) as the surrogate's binomial draws do. The expected weighted goal
// difference is then exact: the means at form 1, weighted by the opponents' weights.
//
// The intransitive family is about the pool rather than the team: three opponents beat each
// other in a cycle (0 beats 1, 1 beats 2, 2 beats 0), half the time with a fourth of mixed
// results, and each is beaten by another strength of the team (its defence, midfield or attack
// line), so a design point trades one opponent against another and the opponents' weights
// decide which design point is best. Their duels are Poisson with the same day form.
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <iostream>
#include <numeric>
#include <stdexcept>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "common/random.h"

namespace {

using dca::Mix64;
using dca::Rng;
using nlohmann::json;

// The values are part of every landscape's random stream: new families go at the end.
enum class Family { kTriples, kSaturating, kWeakestLine, kIntransitive };

double Uniform(Rng& rng, double lo, double hi) {
  return lo + (hi - lo) * rng.NextDouble();
}

// Role weights u^k: k near 0.5 spreads them evenly, near 3 lets a few roles dominate.
std::vector<double> DrawWeights(int n, Rng& rng) {
  const double exponent = Uniform(rng, 0.5, 3.0);
  std::vector<double> weights(n);
  for (double& w : weights) {
    w = std::pow(rng.NextDouble(), exponent);
  }
  return weights;
}

double WeightedMean(const std::vector<double>& weights, const std::vector<double>& quality,
                    const std::vector<int>& roles) {
  double sum = 0.0, total = 0.0;
  for (int i : roles) {
    sum += weights[i] * quality[i];
    total += weights[i];
  }
  return sum / total;
}

// Goals at strength 0 and 1 of an opponent's mapped strength scale.
struct Line {
  double worst = 0.0;
  double best = 0.0;
  double At(double g) const { return worst + (best - worst) * g; }
};

// A logistic step with its midpoint at `middle` and slope `steep`, rescaled to map [0, 1] onto
// [0, 1]: with the midpoint in the lower half, most design points sit on its flat upper part,
// where more strength buys less and less.
struct Saturation {
  double middle = 0.0;
  double steep = 1.0;
  double Raw(double s) const { return 1.0 / (1.0 + std::exp(-steep * (s - middle))); }
  double At(double s) const { return (Raw(s) - Raw(0.0)) / (Raw(1.0) - Raw(0.0)); }
};

// The lines of a formation, defence first: 4-3-3 for ten roles, an empty line dropped.
std::vector<std::vector<int>> FormationLines(int n) {
  const int defence = std::max(1, static_cast<int>(std::lround(0.4 * n)));
  const int midfield = std::max(1, static_cast<int>(std::lround(0.3 * n)));
  std::vector<std::vector<int>> lines(3);
  for (int i = 0; i < n; ++i) {
    lines[i < defence ? 0 : i < defence + midfield ? 1 : 2].push_back(i);
  }
  std::erase_if(lines, [](const std::vector<int>& line) { return line.empty(); });
  return lines;
}

struct Strengths {
  double attack = 0.0;
  double defence = 0.0;
  double midfield = 0.0;  // intransitive family only
};

struct Opponent {
  std::string name;
  double weight = 1.0;
  Line goals_for, goals_against;
  Saturation attack, defence;  // saturating family only
  // Intransitive family: how much each of the team's strengths counts against this opponent.
  Strengths needs;
};

// Intransitive family: the team's strength against `o`, its lines' strengths by o's needs.
double StrengthAgainst(const Strengths& s, const Opponent& o) {
  return o.needs.attack * s.attack + o.needs.defence * s.defence + o.needs.midfield * s.midfield;
}

class Landscape {
 public:
  Landscape(Family family, uint64_t seed, int index, int elements);

  // {"id", "elements", "initial", "opponents": [{"name", "weight"}], "optimum"}, and in the
  // intransitive family "payoff": the opponents' expected goal differences in their duels.
  json Describe();
  double Truth(const std::vector<int>& roles_by_rank) const;
  // The expected goal difference against each opponent, which Truth weighs.
  std::vector<double> ByOpponent(const std::vector<int>& roles_by_rank) const;
  // The design point of the largest weighted truth under `weights` (one per opponent), or of
  // the largest worst case over the opponents when `weights` is empty, by exhaustive search:
  // {"design", "by_opponent", "value"}.
  json Optimise(const std::vector<double>& weights) const;
  // Goals for and against of one game.
  std::pair<int, int> Play(const std::vector<int>& roles_by_rank, int opponent, uint64_t seed,
                           uint64_t test) const;
  // Goals of `team` and `opponent` in one duel of the opponents' round robin; throws
  // std::invalid_argument in a family without duels.
  std::pair<int, int> PlayDuel(int team, int opponent, uint64_t seed, uint64_t test) const;
  // The roles (0-based) by rank of a design's elements; throws std::invalid_argument if the
  // design is not a permutation of the landscape's elements.
  std::vector<int> RolesOf(const json& design) const;
  int opponents() const { return static_cast<int>(opponents_.size()); }

 private:
  void DrawOpponents(Rng& rng);
  void DrawCycle(Rng& rng);
  std::vector<double> QualityOf(const std::vector<int>& roles_by_rank) const;
  Strengths RawStrengths(const std::vector<double>& quality) const;
  // A line's strength (defence 0, midfield 1, attack 2) in the intransitive family.
  double LineStrength(const std::vector<double>& quality, size_t line) const;
  // Mapped onto [0, 1] by the range over all design points.
  Strengths MappedStrengths(const std::vector<int>& roles_by_rank) const;
  // The expected goals for and against at form 1.
  std::pair<double, double> Means(const Strengths& s, const Opponent& o) const;
  // Calls `visit` with every order of the roles (lexicographic in the elements).
  template <typename Visit>
  void EveryDesign(Visit visit) const;

  Family family_;
  int n_;
  std::vector<int> all_;                 // every role
  std::vector<double> weights_;          // per role: the attacking, or only, strength's weights
  std::vector<double> defence_weights_;  // saturating: the defending strength's weights
  struct Triple {
    int a, b, c;
    double weight;
  };
  std::vector<Triple> triples_;
  std::vector<std::vector<int>> lines_;  // weakest-line: defence, midfield, attack
  std::vector<double> line_factor_;      // how much of its line's strength counts
  double whole_team_share_ = 0.0;        // weakest-line, intransitive: the whole team's share
  Strengths lo_, hi_;                    // raw strengths' range over all design points
  std::vector<Opponent> opponents_;
  // Intransitive family: the duels' expected goal differences (row against column) and each
  // pair's mean goals per side.
  std::vector<std::vector<double>> duel_payoff_, duel_goals_;
  std::vector<int> initial_;
};

Landscape::Landscape(Family family, uint64_t seed, int index, int elements)
    : family_(family), n_(elements), all_(elements) {
  std::iota(all_.begin(), all_.end(), 0);
  // Every family and index a stream of its own; the tag keeps them apart from dca's draws.
  Rng rng(Mix64(Mix64(seed ^ (0x6c616e64ULL + static_cast<uint64_t>(family) * 0x9e37ULL)) +
                static_cast<uint64_t>(index)));
  weights_ = DrawWeights(n_, rng);
  const double total_weight = std::accumulate(weights_.begin(), weights_.end(), 0.0);
  if (family_ == Family::kTriples) {
    // 2-4 triples of distinct roles, together about as strong as all the role weights.
    const int count = 2 + static_cast<int>(rng.NextBelow(3));
    for (int t = 0; t < count; ++t) {
      std::vector<int> roles(n_);
      std::iota(roles.begin(), roles.end(), 0);
      for (int i = 0; i < 3; ++i) {
        std::swap(roles[i], roles[i + rng.NextBelow(n_ - i)]);
      }
      triples_.push_back(
          {roles[0], roles[1], roles[2], Uniform(rng, 0.5, 1.5) * total_weight / count});
    }
  } else if (family_ == Family::kSaturating) {
    defence_weights_ = DrawWeights(n_, rng);
  } else if (family_ == Family::kWeakestLine) {
    // 4-3-3 for ten roles, as the neighbours family of bench/landscape.cpp.
    lines_ = FormationLines(n_);
    for (size_t l = 0; l < lines_.size(); ++l) {
      line_factor_.push_back(Uniform(rng, 0.6, 1.0));
    }
    whole_team_share_ = Uniform(rng, 0.1, 0.4);
  } else {
    // The lines share the best ranks: what one line gets, the others do not.
    lines_ = FormationLines(n_);
    whole_team_share_ = Uniform(rng, 0.0, 0.05);
  }

  lo_ = {1e300, 1e300, 1e300};
  hi_ = {-1e300, -1e300, -1e300};
  EveryDesign([&](const std::vector<int>& roles) {
    const Strengths s = RawStrengths(QualityOf(roles));
    lo_ = {std::min(lo_.attack, s.attack), std::min(lo_.defence, s.defence),
           std::min(lo_.midfield, s.midfield)};
    hi_ = {std::max(hi_.attack, s.attack), std::max(hi_.defence, s.defence),
           std::max(hi_.midfield, s.midfield)};
  });

  if (family_ == Family::kIntransitive) {
    DrawCycle(rng);
  } else {
    DrawOpponents(rng);
  }
  initial_.resize(n_);
  std::iota(initial_.begin(), initial_.end(), 0);
  for (int i = n_; i > 1; --i) {
    std::swap(initial_[i - 1], initial_[rng.NextBelow(i)]);
  }
}

// Opponents from much weaker to much stronger, as bench/landscape.cpp's, with Poisson means of
// up to 5 goals a game.
void Landscape::DrawOpponents(Rng& rng) {
  constexpr double kMostGoals = 5.0;
  const int count = 1 + static_cast<int>(rng.NextBelow(3));
  for (int o = 0; o < count; ++o) {
    Opponent opponent;
    opponent.name = "opponent" + std::to_string(o);
    opponent.weight = Uniform(rng, 0.2, 1.0);
    const double strength = rng.NextDouble();
    const double steep = Uniform(rng, 0.2, 1.0);
    opponent.goals_for.best = kMostGoals * (0.1 + 0.9 * (1.0 - strength)) * Uniform(rng, 0.5, 1.0);
    opponent.goals_for.worst = opponent.goals_for.best * (1.0 - steep);
    opponent.goals_against.best = kMostGoals * 0.5 * strength * rng.NextDouble();
    opponent.goals_against.worst =
        opponent.goals_against.best + kMostGoals * steep * (0.3 + 0.7 * strength);
    opponent.attack = {Uniform(rng, 0.0, 0.5), Uniform(rng, 4.0, 12.0)};
    opponent.defence = {Uniform(rng, 0.0, 0.5), Uniform(rng, 4.0, 12.0)};
    opponents_.push_back(opponent);
  }
}

// Three opponents in a cycle of duels, each beaten by another line of the team, and half the
// time a fourth whose duels and needs are mixed. Against each the team's goal difference is
// linear in its strength there, and zero at most 0.02 above the largest strength the team can
// have against all of them at once: no design point beats every opponent, and one strong
// against some is weak against another, so the opponents' weights decide which is best.
void Landscape::DrawCycle(Rng& rng) {
  const int count = 3 + static_cast<int>(rng.NextBelow(2));
  std::array<int, 3> key = {0, 1, 2};  // the line each cycle opponent needs most
  for (int i = 3; i > 1; --i) {
    std::swap(key[i - 1], key[rng.NextBelow(i)]);
  }
  for (int o = 0; o < count; ++o) {
    std::array<double, 3> needs{};  // defence, midfield, attack
    if (o < 3) {
      const double main = Uniform(rng, 0.9, 1.0);
      const double split = rng.NextDouble();
      needs[key[o]] = main;
      needs[(key[o] + 1) % 3] = (1.0 - main) * split;
      needs[(key[o] + 2) % 3] = (1.0 - main) * (1.0 - split);
    } else {
      double total = 0.0;
      for (double& n : needs) {
        n = rng.NextDouble() + 0.1;
        total += n;
      }
      for (double& n : needs) {
        n /= total;
      }
    }
    Opponent opponent;
    opponent.name = "opponent" + std::to_string(o);
    opponent.needs = {.attack = needs[2], .defence = needs[0], .midfield = needs[1]};
    opponents_.push_back(opponent);
  }
  // The largest over design points of the team's smallest strength against an opponent.
  double maximin = -1e300;
  EveryDesign([&](const std::vector<int>& roles) {
    const Strengths s = MappedStrengths(roles);
    double weakest = 1e300;
    for (const Opponent& o : opponents_) {
      weakest = std::min(weakest, StrengthAgainst(s, o));
    }
    maximin = std::max(maximin, weakest);
  });
  for (Opponent& o : opponents_) {
    const double zero = maximin + Uniform(rng, 0.0, 0.02);  // where the games are even
    const double slope = Uniform(rng, 3.0, 6.0);            // goal difference per unit of strength
    const double attack_share = Uniform(rng, 0.3, 0.7);     // of the slope, from goals scored
    const double against_range = (1.0 - attack_share) * slope;
    // Goals conceded from `against_best` (strength 1) up; the goals scored at strength 0 are
    // what is left of the goal difference there, at least 0.05.
    const double against_best =
        std::max(Uniform(rng, 0.2, 0.8), slope * zero + 0.05 - against_range);
    o.goals_against = {.worst = against_best + against_range, .best = against_best};
    o.goals_for.worst = o.goals_against.worst - slope * zero;
    o.goals_for.best = o.goals_for.worst + attack_share * slope;
  }
  duel_payoff_.assign(count, std::vector<double>(count, 0.0));
  duel_goals_.assign(count, std::vector<double>(count, 0.0));
  auto set = [&](int a, int b, double margin) {
    duel_payoff_[a][b] = margin;
    duel_payoff_[b][a] = -margin;
  };
  for (int o = 0; o < 3; ++o) {
    set(o, (o + 1) % 3, Uniform(rng, 0.3, 1.5));
  }
  for (int o = 0; o < 3 && count == 4; ++o) {
    set(3, o, Uniform(rng, -1.2, 1.2));
  }
  for (int a = 0; a < count; ++a) {
    for (int b = a + 1; b < count; ++b) {
      // Mean goals per side: the winner's base + margin / 2, the loser's base - margin / 2.
      const double base = std::max(Uniform(rng, 1.0, 2.0), std::abs(duel_payoff_[a][b]) / 2 + 0.2);
      duel_goals_[a][b] = duel_goals_[b][a] = base;
    }
  }
}

template <typename Visit>
void Landscape::EveryDesign(Visit visit) const {
  std::vector<int> roles(n_);
  std::iota(roles.begin(), roles.end(), 0);
  do {
    visit(roles);
  } while (std::next_permutation(roles.begin(), roles.end()));
}

std::vector<double> Landscape::QualityOf(const std::vector<int>& roles_by_rank) const {
  std::vector<double> quality(n_);
  for (int r = 0; r < n_; ++r) {
    quality[roles_by_rank[r]] = n_ == 1 ? 1.0 : 1.0 - static_cast<double>(r) / (n_ - 1);
  }
  return quality;
}

Strengths Landscape::RawStrengths(const std::vector<double>& q) const {
  switch (family_) {
    case Family::kTriples: {
      // A triple pays only when all three of its roles are in the top half of the ranks, and
      // most when all three have the best types.
      auto strong = [](double x) { return std::max(0.0, 2.0 * x - 1.0); };
      double sum = 0.0, total = 0.0;
      for (int i = 0; i < n_; ++i) {
        sum += weights_[i] * q[i];
        total += weights_[i];
      }
      for (const Triple& t : triples_) {
        sum += t.weight * strong(q[t.a]) * strong(q[t.b]) * strong(q[t.c]);
        total += t.weight;
      }
      return {sum / total, sum / total};
    }
    case Family::kSaturating:
      return {WeightedMean(weights_, q, all_), WeightedMean(defence_weights_, q, all_)};
    case Family::kIntransitive:
      return {LineStrength(q, 2), LineStrength(q, 0), LineStrength(q, 1)};
    case Family::kWeakestLine: {
      double weakest = 1e300;
      for (size_t l = 0; l < lines_.size(); ++l) {
        weakest = std::min(weakest, line_factor_[l] * WeightedMean(weights_, q, lines_[l]));
      }
      const double s =
          (1.0 - whole_team_share_) * weakest + whole_team_share_ * WeightedMean(weights_, q, all_);
      return {s, s};
    }
  }
  return {};
}

double Landscape::LineStrength(const std::vector<double>& q, size_t line) const {
  // A formation of fewer than three lines (two or three roles) lacks the attack: the whole
  // team stands in for it.
  const double own = line < lines_.size() ? WeightedMean(weights_, q, lines_[line])
                                          : WeightedMean(weights_, q, all_);
  return (1.0 - whole_team_share_) * own + whole_team_share_ * WeightedMean(weights_, q, all_);
}

Strengths Landscape::MappedStrengths(const std::vector<int>& roles_by_rank) const {
  const Strengths s = RawStrengths(QualityOf(roles_by_rank));
  auto map = [](double x, double lo, double hi) { return hi > lo ? (x - lo) / (hi - lo) : 0.5; };
  return {map(s.attack, lo_.attack, hi_.attack), map(s.defence, lo_.defence, hi_.defence),
          map(s.midfield, lo_.midfield, hi_.midfield)};
}

std::pair<double, double> Landscape::Means(const Strengths& s, const Opponent& o) const {
  if (family_ == Family::kSaturating) {
    return {o.goals_for.At(o.attack.At(s.attack)), o.goals_against.At(o.defence.At(s.defence))};
  }
  if (family_ == Family::kIntransitive) {
    const double against_this =
        o.needs.attack * s.attack + o.needs.defence * s.defence + o.needs.midfield * s.midfield;
    return {o.goals_for.At(against_this), o.goals_against.At(against_this)};
  }
  return {o.goals_for.At(s.attack), o.goals_against.At(s.defence)};
}

std::vector<double> Landscape::ByOpponent(const std::vector<int>& roles_by_rank) const {
  const Strengths s = MappedStrengths(roles_by_rank);
  std::vector<double> differences;
  for (const Opponent& o : opponents_) {
    const auto [goals_for, goals_against] = Means(s, o);
    differences.push_back(goals_for - goals_against);
  }
  return differences;
}

double Landscape::Truth(const std::vector<int>& roles_by_rank) const {
  const std::vector<double> differences = ByOpponent(roles_by_rank);
  double weighted = 0.0, total = 0.0;
  for (size_t o = 0; o < opponents_.size(); ++o) {
    weighted += opponents_[o].weight * differences[o];
    total += opponents_[o].weight;
  }
  return weighted / total;
}

json Landscape::Optimise(const std::vector<double>& weights) const {
  if (!weights.empty() && weights.size() != opponents_.size()) {
    throw std::invalid_argument("\"weights\" must have one number per opponent (" +
                                std::to_string(opponents_.size()) + "), got " +
                                std::to_string(weights.size()));
  }
  auto value_of = [&](const std::vector<double>& differences) {
    if (weights.empty()) {
      return *std::min_element(differences.begin(), differences.end());
    }
    double weighted = 0.0, total = 0.0;
    for (size_t o = 0; o < differences.size(); ++o) {
      weighted += weights[o] * differences[o];
      total += weights[o];
    }
    return weighted / total;
  };
  std::vector<int> best_roles;
  double best = -1e300;
  EveryDesign([&](const std::vector<int>& roles) {
    const double v = value_of(ByOpponent(roles));
    if (v > best) {
      best = v;
      best_roles = roles;
    }
  });
  json design = json::array();
  for (int r : best_roles) {
    design.push_back(r + 2);
  }
  return {{"design", design}, {"by_opponent", ByOpponent(best_roles)}, {"value", best}};
}

// Poisson by inversion: one uniform per draw, so equal means and uniforms give equal goals.
int Poisson(double mean, Rng& rng) {
  const double u = rng.NextDouble();
  double p = std::exp(-mean), cumulative = p;
  int k = 0;
  while (u > cumulative && k < 1000) {
    ++k;
    p *= mean / k;
    cumulative += p;
  }
  return k;
}

std::pair<int, int> Landscape::Play(const std::vector<int>& roles_by_rank, int opponent,
                                    uint64_t seed, uint64_t test) const {
  const Opponent& o = opponents_.at(opponent);
  const Strengths s = MappedStrengths(roles_by_rank);
  Rng form(Mix64(seed ^ 0x666f726dULL));  // "form": the seed's alone, shared by every candidate
  const double form_for = 2.0 * form.NextDouble();
  const double form_against = 2.0 * form.NextDouble();
  Rng noise(Mix64(Mix64(seed ^ 0x676f616cULL) + test));  // "goal": fresh in every test
  const auto [mean_for, mean_against] = Means(s, o);
  const int goals_for = Poisson(mean_for * form_for, noise);
  const int goals_against = Poisson(mean_against * form_against, noise);
  return {goals_for, goals_against};
}

std::pair<int, int> Landscape::PlayDuel(int team, int opponent, uint64_t seed,
                                        uint64_t test) const {
  if (duel_payoff_.empty()) {
    throw std::invalid_argument(
        "this family has no tournament: its opponents meet only the optimised team");
  }
  const int count = static_cast<int>(duel_payoff_.size());
  if (team < 0 || team >= count || opponent < 0 || opponent >= count || team == opponent) {
    throw std::invalid_argument("no duel of team " + std::to_string(team) + " against opponent " +
                                std::to_string(opponent) + " among " + std::to_string(count) +
                                " opponents");
  }
  // The same day form and noise streams as the team's games: a duel is a game of the pool.
  Rng form(Mix64(seed ^ 0x666f726dULL));
  const double form_team = 2.0 * form.NextDouble();
  const double form_opponent = 2.0 * form.NextDouble();
  Rng noise(Mix64(Mix64(seed ^ 0x676f616cULL) + test));
  const double base = duel_goals_[team][opponent];
  const double margin = duel_payoff_[team][opponent];
  const int goals_team = Poisson((base + margin / 2) * form_team, noise);
  const int goals_opponent = Poisson((base - margin / 2) * form_opponent, noise);
  return {goals_team, goals_opponent};
}

std::vector<int> Landscape::RolesOf(const json& design) const {
  if (!design.is_array() || static_cast<int>(design.size()) != n_) {
    throw std::invalid_argument("\"design\" must be an array of the " + std::to_string(n_) +
                                " elements 2.." + std::to_string(n_ + 1) + ", got " +
                                design.dump());
  }
  std::vector<int> roles;
  std::vector<bool> seen(n_, false);
  for (const json& e : design) {
    const int role = e.is_number_integer() ? e.get<int>() - 2 : -1;
    if (role < 0 || role >= n_ || seen[role]) {
      throw std::invalid_argument("\"design\" is not a permutation of the elements 2.." +
                                  std::to_string(n_ + 1) + ": " + design.dump());
    }
    seen[role] = true;
    roles.push_back(role);
  }
  return roles;
}

json Landscape::Describe() {
  auto elements_of = [](const std::vector<int>& roles) {
    json out = json::array();
    for (int r : roles) {
      out.push_back(r + 2);
    }
    return out;
  };
  // The optimum by exhaustive search; ties keep the lexicographically first, as the surrogate's.
  std::vector<int> optimum;
  double best = -1e300;
  EveryDesign([&](const std::vector<int>& roles) {
    const double t = Truth(roles);
    if (t > best) {
      best = t;
      optimum = roles;
    }
  });
  // A start that is already optimal leaves nothing to find (a few elements can draw one):
  // rotate it until it is not, as long as any rotation is not.
  for (int turn = 0; turn < n_ && !(Truth(initial_) < best); ++turn) {
    std::rotate(initial_.begin(), initial_.begin() + 1, initial_.end());
  }
  json opponents = json::array();
  for (const Opponent& o : opponents_) {
    opponents.push_back({{"name", o.name}, {"weight", o.weight}});
  }
  json description = {{"elements", elements_of(all_)},
                      {"initial", elements_of(initial_)},
                      {"opponents", opponents},
                      {"optimum", elements_of(optimum)}};
  if (!duel_payoff_.empty()) {
    description["payoff"] = duel_payoff_;
  }
  return description;
}

json Answer(Landscape& landscape, const json& request) {
  json answer = {{"id", request.at("id")}};
  if (request.value("describe", false)) {
    answer.update(landscape.Describe());
    return answer;
  }
  if (request.contains("optimise")) {
    const json& what = request.at("optimise");
    answer.update(landscape.Optimise(what.value("worst_case", false)
                                         ? std::vector<double>{}
                                         : what.at("weights").get<std::vector<double>>()));
    return answer;
  }
  if (request.contains("team_index")) {
    const auto [goals_team, goals_opponent] = landscape.PlayDuel(
        request.at("team_index").get<int>(), request.at("opponent_index").get<int>(),
        request.at("seed").get<uint64_t>(), request.at("test").get<uint64_t>());
    answer["goals_for"] = goals_team;
    answer["goals_against"] = goals_opponent;
    return answer;
  }
  const std::vector<int> roles = landscape.RolesOf(request.at("design"));
  if (request.value("truth", false)) {
    answer["goal_difference"] = landscape.Truth(roles);
    answer["by_opponent"] = landscape.ByOpponent(roles);
    return answer;
  }
  const int opponent = request.at("opponent_index").get<int>();
  if (opponent < 0 || opponent >= landscape.opponents()) {
    throw std::invalid_argument("no opponent of index " + std::to_string(opponent));
  }
  const auto [goals_for, goals_against] = landscape.Play(
      roles, opponent, request.at("seed").get<uint64_t>(), request.at("test").get<uint64_t>());
  answer["goals_for"] = goals_for;
  answer["goals_against"] = goals_against;
  return answer;
}

int Usage(const std::string& problem) {
  std::cerr << "dca-bench-landscape-game: " << problem
            << "\nusage: dca-bench-landscape-game --family "
               "triples|saturating|weakest-line|intransitive --seed S --index I [--elements N "
               "(2..11, default 10)]\n";
  return 2;
}

}  // namespace

int main(int argc, char** argv) {
  std::string family_name;
  uint64_t seed = 0;
  int index = -1, elements = 10;
  bool have_seed = false;
  for (int i = 1; i < argc; ++i) {
    const std::string arg = argv[i];
    if (i + 1 >= argc) {
      return Usage(arg + " needs a value");
    }
    const std::string value = argv[++i];
    try {
      if (arg == "--family") {
        family_name = value;
      } else if (arg == "--seed") {
        seed = std::stoull(value);
        have_seed = true;
      } else if (arg == "--index") {
        index = std::stoi(value);
      } else if (arg == "--elements") {
        elements = std::stoi(value);
      } else {
        return Usage("unknown argument " + arg);
      }
    } catch (const std::logic_error&) {
      return Usage(arg + " must be a number, got " + value);
    }
  }
  Family family;
  if (family_name == "triples") {
    family = Family::kTriples;
  } else if (family_name == "saturating") {
    family = Family::kSaturating;
  } else if (family_name == "weakest-line") {
    family = Family::kWeakestLine;
  } else if (family_name == "intransitive") {
    family = Family::kIntransitive;
  } else {
    return Usage("--family must be triples, saturating, weakest-line or intransitive, got \"" +
                 family_name + "\"");
  }
  if (!have_seed || index < 0) {
    return Usage("--seed and --index (at least 0) are required");
  }
  if (elements < 2 || elements > 11) {
    return Usage("--elements must lie within 2..11, got " + std::to_string(elements));
  }

  Landscape landscape(family, seed, index, elements);
  std::ios::sync_with_stdio(false);
  std::string line;
  while (std::getline(std::cin, line)) {
    json answer;
    try {
      const json request = json::parse(line);
      try {
        answer = Answer(landscape, request);
      } catch (const std::exception& e) {
        answer = {{"id", request.value("id", "")}, {"error", e.what()}};
      }
    } catch (const json::exception& e) {
      answer = {{"id", ""}, {"error", std::string("not a JSON request: ") + e.what()}};
    }
    std::cout << answer.dump() << "\n" << std::flush;
  }
  return 0;
}
