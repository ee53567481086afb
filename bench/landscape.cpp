#include "bench/landscape.h"

#include <algorithm>
#include <cmath>
#include <set>
#include <stdexcept>
#include <utility>
#include <vector>

#include "common/random.h"

namespace dca::bench {

namespace {

using nlohmann::json;

double Uniform(Rng& rng, double lo, double hi) {
  return lo + (hi - lo) * rng.NextDouble();
}

std::vector<Element> Shuffled(std::vector<Element> order, Rng& rng) {
  for (size_t i = order.size(); i > 1; --i) {
    std::swap(order[i - 1], order[rng.NextBelow(i)]);
  }
  return order;
}

// Role weights u^k: k near 0.5 spreads them evenly, near 3 lets a few roles dominate.
json DrawRoleWeights(const std::vector<Element>& elements, Rng& rng) {
  const double exponent = Uniform(rng, 0.5, 3.0);
  json weights = json::object();
  for (Element e : elements) {
    weights[std::to_string(e)] = std::pow(rng.NextDouble(), exponent);
  }
  return weights;
}

// Pairwise couplings of either sign. The scale, relative to the mean role weight, is one of
// none (additive), weak, comparable or dominant, and one coupling in five is three times
// larger: some landscapes are nearly additive, others far from any sort by role weight.
json DrawInteractions(const std::vector<Element>& elements, double mean_weight, Rng& rng) {
  static constexpr double kScales[] = {0.0, 0.25, 1.0, 4.0};
  const double scale = kScales[rng.NextBelow(4)] * mean_weight;
  json interactions = json::array();
  if (scale == 0.0) {
    return interactions;
  }
  std::vector<std::pair<Element, Element>> pairs;
  for (size_t a = 0; a < elements.size(); ++a) {
    for (size_t b = a + 1; b < elements.size(); ++b) {
      pairs.emplace_back(elements[a], elements[b]);
    }
  }
  const size_t count = 1 + rng.NextBelow(pairs.size());
  for (size_t i = 0; i < count; ++i) {  // a partial Fisher-Yates: `count` distinct pairs
    std::swap(pairs[i], pairs[i + rng.NextBelow(pairs.size() - i)]);
    const double large = rng.NextDouble() < 0.2 ? 3.0 : 1.0;
    const double weight = scale * large * Uniform(rng, -1.0, 1.0);
    interactions.push_back({{"a", pairs[i].first}, {"b", pairs[i].second}, {"weight", weight}});
  }
  return interactions;
}

// The line through (lo, at_lo) and (hi, at_hi) as the config spells it: goals at strength 0
// and at strength 1. Drawing the goals at the ends of the model's strength range keeps them
// within [0, chances] by construction; ParseConfig checks it all the same.
json Line(double lo, double at_lo, double hi, double at_hi) {
  const double slope = (at_hi - at_lo) / (hi - lo);
  const double at_zero = at_lo - slope * lo;
  return json::array({at_zero, at_zero + slope});
}

// 1 to 3 opponents from much weaker to much stronger than the optimised team; how steeply
// their goals change with its strength (the landscape's signal against the game's noise)
// varies as widely.
json DrawOpponents(const StrengthRange& range, int chances, Rng& rng) {
  json opponents = json::array();
  const int count = 1 + static_cast<int>(rng.NextBelow(3));
  for (int o = 0; o < count; ++o) {
    const double strength = rng.NextDouble();  // 0: a weak opponent, 1: a strong one
    const double steep = Uniform(rng, 0.1, 1.0);
    const double for_best = chances * (0.05 + 0.45 * (1.0 - strength)) * Uniform(rng, 0.5, 1.0);
    const double for_worst = for_best * (1.0 - steep);
    const double against_best = chances * 0.3 * strength * Uniform(rng, 0.0, 1.0);
    const double against_worst = against_best + (chances - against_best) * steep;
    opponents.push_back(
        {{"name", "opponent" + std::to_string(o)},
         {"weight", Uniform(rng, 0.2, 1.0)},
         {"surrogate",
          {{"goals_for", Line(range.lo, for_worst, range.hi, for_best)},
           {"goals_against", Line(range.lo, against_worst, range.hi, against_best)}}}});
  }
  return opponents;
}

// The model's strength range of a surrogate section, as ParseConfig will read it.
StrengthRange RangeOf(const json& surrogate) {
  SurrogateConfig config;
  for (const auto& [key, weight] : surrogate["role_weights"].items()) {
    config.role_weights[std::stoi(key)] = weight.get<double>();
  }
  for (const json& i : surrogate["interactions"]) {
    config.interactions.push_back(
        {i["a"].get<Element>(), i["b"].get<Element>(), i["weight"].get<double>()});
  }
  return SurrogateStrengthRange(config);
}

DesignPoint ByRoleWeight(const SurrogateConfig& surrogate) {
  std::vector<Element> order;
  for (const auto& [element, weight] : surrogate.role_weights) {
    order.push_back(element);
  }
  std::stable_sort(order.begin(), order.end(), [&](Element a, Element b) {
    return surrogate.role_weights.at(a) > surrogate.role_weights.at(b);
  });
  return DesignPoint(order);
}

}  // namespace

json PaperSearch() {
  return {{"phase1", {{"initial_games", 2000}, {"games", 1000}, {"threshold_se", 1.0}}},
          {"phase2",
           {{"reevaluate_games", 16000},
            {"games", 16000},
            {"tests", 10},
            {"t_start", 0.1},
            {"t_step", 0.01}}}};
}

double Landscape::ShareOf(const DesignPoint& design) const {
  return (model.TrueFitness(design) - truth_initial) / (truth_optimum - truth_initial);
}

Config Variant(const Landscape& landscape, const json& search) {
  json document = landscape.document;
  document["search"].merge_patch(search);
  return ParseConfig(document, ".");
}

Landscape DrawLandscape(uint64_t seed, int index, const LandscapeOptions& options) {
  Rng rng(Mix64(Mix64(seed) + static_cast<uint64_t>(index)));
  std::vector<Element> elements;
  for (int e = 2; e < 2 + options.elements; ++e) {
    elements.push_back(e);
  }
  const int chances = 16;
  json surrogate = {{"player_types", 18}, {"chances", chances}};
  surrogate["role_weights"] = DrawRoleWeights(elements, rng);
  double mean_weight = 0.0;
  for (const auto& item : surrogate["role_weights"].items()) {
    mean_weight += item.value().get<double>() / static_cast<double>(elements.size());
  }
  surrogate["interactions"] = DrawInteractions(elements, mean_weight, rng);
  const json opponents = DrawOpponents(RangeOf(surrogate), chances, rng);
  const uint64_t run_seed = rng.NextU64() >> 1;

  // A random start; one that is already optimal leaves no improvement to share, so draw again.
  for (int attempt = 0;; ++attempt) {
    const json document = {
        {"run", {{"name", "landscape" + std::to_string(index)}, {"seed", run_seed}}},
        {"design", {{"elements", elements}, {"initial", Shuffled(elements, rng)}}},
        {"opponents", opponents},
        {"evaluation", {{"kind", "surrogate"}}},
        {"surrogate", surrogate},
        {"search", options.search}};
    Config config = ParseConfig(document, ".");
    SurrogateModel model(config.surrogate, config.opponents);
    const DesignPoint optimum = model.Optimum();
    const double truth_initial = model.TrueFitness(config.initial);
    const double truth_optimum = model.TrueFitness(optimum);
    if (!(truth_optimum > truth_initial)) {
      if (attempt > 100) {
        throw std::logic_error("landscape " + std::to_string(index) + " has no improvement");
      }
      continue;
    }
    double max_coupling = 0.0;
    for (const Interaction& i : config.surrogate.interactions) {
      max_coupling = std::max(max_coupling, std::abs(i.weight));
    }
    Landscape landscape{.index = index,
                        .document = document,
                        .config = config,
                        .model = model,
                        .optimum = optimum,
                        .truth_initial = truth_initial,
                        .truth_optimum = truth_optimum,
                        .additive_share = 0.0,
                        .max_coupling_ratio = max_coupling / mean_weight,
                        .interactions = static_cast<int>(config.surrogate.interactions.size())};
    landscape.additive_share = landscape.ShareOf(ByRoleWeight(config.surrogate));
    return landscape;
  }
}

}  // namespace dca::bench
